//! Failed logins, counted per account and per client address over a sliding window: after
//! `max_failures` in `window`, further attempts are refused (429) until the oldest expires. In
//! memory: one process serves a site; a restart forgets, which only helps a locked-out user.

use std::{
    collections::{HashMap, VecDeque},
    net::IpAddr,
    sync::Mutex,
    time::{Duration, Instant},
};

#[derive(Debug)]
pub struct LoginLimiter {
    max_failures: usize,
    window: Duration,
    failures: Mutex<HashMap<Key, VecDeque<Instant>>>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Key {
    Account(String),
    Address(IpAddr),
}

impl LoginLimiter {
    pub fn new(max_failures: usize, window: Duration) -> Self {
        Self {
            max_failures,
            window,
            failures: Mutex::new(HashMap::new()),
        }
    }

    fn keys(username: &str, addr: Option<IpAddr>) -> Vec<Key> {
        let mut keys = vec![Key::Account(username.to_lowercase())];
        keys.extend(addr.map(Key::Address));
        keys
    }

    /// `Err(seconds to wait)` when the account or the address has used up its attempts.
    pub fn check(&self, username: &str, addr: Option<IpAddr>) -> Result<(), u64> {
        let now = Instant::now();
        let mut map = self.failures.lock().expect("login limiter lock");
        let mut wait = None::<Duration>;
        for key in Self::keys(username, addr) {
            if let Some(times) = map.get_mut(&key) {
                while times.front().is_some_and(|t| now - *t >= self.window) {
                    times.pop_front();
                }
                if times.len() >= self.max_failures {
                    let until = self.window - (now - times[0]);
                    wait = Some(wait.map_or(until, |w| w.max(until)));
                }
            }
        }
        match wait {
            Some(w) => Err(w.as_secs().max(1)),
            None => Ok(()),
        }
    }

    pub fn failed(&self, username: &str, addr: Option<IpAddr>) {
        let now = Instant::now();
        let mut map = self.failures.lock().expect("login limiter lock");
        if map.len() > 100_000 {
            // Bounded memory under a flood of made-up names: forget the stale entries.
            let window = self.window;
            map.retain(|_, times| times.back().is_some_and(|t| now - *t < window));
        }
        for key in Self::keys(username, addr) {
            map.entry(key).or_default().push_back(now);
        }
    }

    /// A successful login clears the account's count (not the address's).
    pub fn succeeded(&self, username: &str) {
        let mut map = self.failures.lock().expect("login limiter lock");
        map.remove(&Key::Account(username.to_lowercase()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_per_account_and_per_address() {
        let limiter = LoginLimiter::new(3, Duration::from_secs(60));
        let a: IpAddr = "10.0.0.1".parse().unwrap();
        let b: IpAddr = "10.0.0.2".parse().unwrap();
        for _ in 0..3 {
            assert!(limiter.check("ann", Some(a)).is_ok());
            limiter.failed("ann", Some(a));
        }
        assert!(
            limiter.check("ann", Some(b)).is_err(),
            "the account is locked"
        );
        assert!(
            limiter.check("bob", Some(a)).is_err(),
            "the address is locked"
        );
        assert!(limiter.check("bob", Some(b)).is_ok());
        let wait = limiter.check("ANN", None).unwrap_err();
        assert!((1..=60).contains(&wait), "{wait}");
        limiter.succeeded("ann");
        assert!(limiter.check("ann", Some(b)).is_ok());
    }
}
