//! Sign-in throttling, as django-axes and GitLab do it (OWASP ASVS V2.2): failures slow their
//! source down, and nobody can lock an account they do not hold the password of.
//!
//! Each failed sign-in counts on three keys ([`crate::db::login_throttle`], in the store, so every
//! process on it counts together):
//! - **(account, address)**: the first [`ThrottlePolicy::pair_free`] failures are free; after
//!   that each attempt from that address for that account waits a delay that doubles with each
//!   failure (1 s, 2 s, 4 s, … up to [`ThrottlePolicy::max_delay`]) after the last one: an
//!   attempt sooner is answered 429 with `Retry-After`, and its password is not checked. A
//!   progressive delay, not a lock: the right password from there gets in once the delay is over.
//! - **address**, whatever the account: the same after [`ThrottlePolicy::address_free`] failures
//!   (many, so that an office behind one NAT address is not slowed by its own typos).
//! - **account**, from whatever address: after [`ThrottlePolicy::account_free`] failures, every
//!   attempt for the account is *held* (answered late, never refused) by at most
//!   [`ThrottlePolicy::account_max_hold`]: a guesser spread over many addresses is slowed, and
//!   the right password from a new address still signs in within a few seconds.
//!
//! A count starts again after [`ThrottlePolicy::window`] without failures; a successful sign-in
//! clears its (account, address) count. Refused attempts are not failures (the password was not
//! checked), so hammering does not lengthen the delay. Within one process, one attempt per
//! (account, address) is checked at a time, so a burst of parallel guesses cannot all pass the
//! check before the first failure is counted.
//!
//! Accounts are keyed in lower case; IPv6 addresses by their /64 (what one host is given).

use std::{
    collections::HashSet,
    net::IpAddr,
    sync::Mutex,
    time::{Duration, SystemTime, UNIX_EPOCH},
};

use crate::db::{
    Db,
    login_throttle::{self, Count, Counts},
};

/// The throttle's thresholds and delays.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ThrottlePolicy {
    /// Failures of one account from one address before its attempts are delayed.
    pub pair_free: i64,
    /// Failures from one address, over all accounts, before its attempts are delayed.
    pub address_free: i64,
    /// Failures of one account, over all addresses, before its attempts are held.
    pub account_free: i64,
    /// The first delay; each further failure doubles it.
    pub first_delay: Duration,
    /// The longest delay of an (account, address) or an address.
    pub max_delay: Duration,
    /// The longest an attempt is held for its account's failures.
    pub account_max_hold: Duration,
    /// A key's count starts again this long after its last failure.
    pub window: Duration,
}

impl Default for ThrottlePolicy {
    fn default() -> Self {
        Self {
            pair_free: 5,
            address_free: 100,
            account_free: 10,
            first_delay: Duration::from_secs(1),
            max_delay: Duration::from_secs(15 * 60),
            account_max_hold: Duration::from_secs(3),
            window: Duration::from_secs(3600),
        }
    }
}

/// Which key refused an attempt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// This account from this address.
    Pair,
    /// This address.
    Address,
}

impl Scope {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Pair => "account and address",
            Self::Address => "address",
        }
    }
}

/// What to do with an attempt, before its password is checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Check the password, after holding the answer this long (zero: at once).
    Proceed { hold: Duration },
    /// Answer 429: the key `scope` may try again in `retry_after`.
    Refuse { scope: Scope, retry_after: Duration },
}

fn ms(d: Duration) -> i64 {
    i64::try_from(d.as_millis()).unwrap_or(i64::MAX)
}

impl ThrottlePolicy {
    /// The delay after `failures` failures of a key that has `free` of them (none before).
    fn delay(&self, failures: i64, free: i64, cap: Duration) -> Option<Duration> {
        let beyond = failures.checked_sub(free).filter(|b| *b >= 0)?;
        // 2^20 s is beyond any cap: no overflow.
        let delay = self.first_delay.saturating_mul(1 << beyond.min(20));
        Some(delay.min(cap))
    }

    /// How long from `now_ms` until `count` (with `free` failures) may try again; zero if it may.
    fn wait(&self, count: Count, free: i64, cap: Duration, now_ms: i64) -> Duration {
        let Some(delay) = self.delay(count.failures, free, cap) else {
            return Duration::ZERO;
        };
        let until = count.last_failure_ms.saturating_add(ms(delay));
        Duration::from_millis(u64::try_from(until - now_ms).unwrap_or(0))
    }

    /// The verdict on an attempt whose keys have these live counts, at `now_ms`.
    pub fn verdict(&self, counts: &Counts, now_ms: i64) -> Verdict {
        let refusals = [
            (
                Scope::Pair,
                self.wait(counts.pair, self.pair_free, self.max_delay, now_ms),
            ),
            (
                Scope::Address,
                self.wait(counts.address, self.address_free, self.max_delay, now_ms),
            ),
        ];
        if let Some((scope, retry_after)) = refusals
            .into_iter()
            .filter(|(_, wait)| !wait.is_zero())
            .max_by_key(|(_, wait)| *wait)
        {
            return Verdict::Refuse { scope, retry_after };
        }
        let hold = self.wait(
            counts.account,
            self.account_free,
            self.account_max_hold,
            now_ms,
        );
        Verdict::Proceed {
            hold: hold.min(self.account_max_hold),
        }
    }
}

/// The account's key: its name in lower case, at most 256 characters.
pub fn account_key(username: &str) -> String {
    username.trim().to_lowercase().chars().take(256).collect()
}

/// The address's key: an IPv4 address, or an IPv6 address's /64.
pub fn address_key(addr: IpAddr) -> String {
    match addr.to_canonical() {
        IpAddr::V4(v4) => v4.to_string(),
        IpAddr::V6(v6) => {
            let s = v6.segments();
            let prefix = std::net::Ipv6Addr::new(s[0], s[1], s[2], s[3], 0, 0, 0, 0);
            format!("{prefix}/64")
        }
    }
}

/// Now, Unix ms.
pub fn now_ms() -> i64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, ms)
}

/// The throttle the login route asks: the policy, and the (account, address) pairs this process
/// is checking now.
#[derive(Debug)]
pub struct LoginThrottle {
    pub policy: ThrottlePolicy,
    in_flight: Mutex<HashSet<(String, String)>>,
}

/// An attempt being checked (see [`LoginThrottle::begin`]); its pair is free again when dropped.
#[derive(Debug)]
pub struct Attempt<'a> {
    throttle: &'a LoginThrottle,
    pub account: String,
    pub address: String,
}

impl Drop for Attempt<'_> {
    fn drop(&mut self) {
        self.throttle
            .in_flight
            .lock()
            .expect("login throttle lock")
            .remove(&(
                std::mem::take(&mut self.account),
                std::mem::take(&mut self.address),
            ));
    }
}

impl LoginThrottle {
    pub fn new(policy: ThrottlePolicy) -> Self {
        Self {
            policy,
            in_flight: Mutex::new(HashSet::new()),
        }
    }

    /// Start checking an attempt of `username` from `addr`; `None` while another attempt of the
    /// same pair is being checked in this process.
    pub fn begin(&self, username: &str, addr: IpAddr) -> Option<Attempt<'_>> {
        let account = account_key(username);
        let address = address_key(addr);
        let fresh = self
            .in_flight
            .lock()
            .expect("login throttle lock")
            .insert((account.clone(), address.clone()));
        fresh.then_some(Attempt {
            throttle: self,
            account,
            address,
        })
    }

    fn since_ms(&self, now_ms: i64) -> i64 {
        now_ms.saturating_sub(ms(self.policy.window))
    }

    /// The verdict on `attempt` now.
    pub async fn check(&self, db: &Db, attempt: &Attempt<'_>) -> Result<Verdict, sqlx::Error> {
        let now = now_ms();
        let counts =
            login_throttle::get(db, &attempt.account, &attempt.address, self.since_ms(now)).await?;
        Ok(self.policy.verdict(&counts, now))
    }

    /// Count `attempt` as failed; the counts after it. Stale keys are forgotten on the way.
    pub async fn failed(&self, db: &Db, attempt: &Attempt<'_>) -> Result<Counts, sqlx::Error> {
        let now = now_ms();
        let since = self.since_ms(now);
        let counts =
            login_throttle::record_failure(db, &attempt.account, &attempt.address, now, since)
                .await?;
        login_throttle::forget_stale(db, since).await?;
        Ok(counts)
    }

    /// `attempt` signed in: its pair starts afresh.
    pub async fn succeeded(&self, db: &Db, attempt: &Attempt<'_>) -> Result<(), sqlx::Error> {
        login_throttle::clear_pair(db, &attempt.account, &attempt.address).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(failures: i64, last_failure_ms: i64) -> Count {
        Count {
            failures,
            last_failure_ms,
        }
    }

    #[test]
    fn a_pair_is_delayed_progressively_after_its_free_failures() {
        let p = ThrottlePolicy::default();
        let at = |failures, last, now| {
            p.verdict(
                &Counts {
                    pair: count(failures, last),
                    ..Counts::default()
                },
                now,
            )
        };
        let go = Verdict::Proceed {
            hold: Duration::ZERO,
        };
        assert_eq!(at(4, 1000, 1000), go, "four failures are free");
        let refuse = |ms| Verdict::Refuse {
            scope: Scope::Pair,
            retry_after: Duration::from_millis(ms),
        };
        assert_eq!(at(5, 1000, 1000), refuse(1000), "the fifth delays by 1 s");
        assert_eq!(at(5, 1000, 1600), refuse(400));
        assert_eq!(at(5, 1000, 2000), go, "and not longer");
        assert_eq!(at(6, 1000, 1000), refuse(2000), "each failure doubles it");
        assert_eq!(at(8, 1000, 1000), refuse(8000));
        assert_eq!(at(20, 0, 0), refuse(15 * 60 * 1000), "up to 15 min");
        assert_eq!(
            at(i64::MAX, 0, 0),
            refuse(15 * 60 * 1000),
            "whatever the count"
        );
    }

    #[test]
    fn an_address_is_delayed_only_after_many_failures() {
        let p = ThrottlePolicy::default();
        let at = |failures| {
            p.verdict(
                &Counts {
                    address: count(failures, 0),
                    ..Counts::default()
                },
                0,
            )
        };
        assert!(matches!(at(99), Verdict::Proceed { .. }));
        assert_eq!(
            at(101),
            Verdict::Refuse {
                scope: Scope::Address,
                retry_after: Duration::from_secs(2)
            }
        );
    }

    #[test]
    fn an_account_is_held_a_few_seconds_at_most_never_refused() {
        let p = ThrottlePolicy::default();
        let at = |failures, now| {
            p.verdict(
                &Counts {
                    account: count(failures, 0),
                    ..Counts::default()
                },
                now,
            )
        };
        let hold = |ms| Verdict::Proceed {
            hold: Duration::from_millis(ms),
        };
        assert_eq!(at(9, 0), hold(0));
        assert_eq!(at(10, 0), hold(1000));
        assert_eq!(at(11, 500), hold(1500));
        assert_eq!(at(1_000_000, 0), hold(3000), "3 s at most");
        assert_eq!(
            at(1_000_000, 3000),
            hold(0),
            "counted from the last failure"
        );
    }

    #[test]
    fn the_longer_refusal_wins() {
        let p = ThrottlePolicy::default();
        let counts = Counts {
            pair: count(5, 0),
            address: count(102, 0),
            account: count(50, 0),
        };
        assert_eq!(
            p.verdict(&counts, 0),
            Verdict::Refuse {
                scope: Scope::Address,
                retry_after: Duration::from_secs(4)
            }
        );
    }

    #[test]
    fn keys() {
        assert_eq!(account_key(" Manager "), "manager");
        assert_eq!(account_key(&"x".repeat(1000)).len(), 256);
        assert_eq!(address_key("10.0.0.7".parse().unwrap()), "10.0.0.7");
        assert_eq!(
            address_key("::ffff:10.0.0.7".parse().unwrap()),
            "10.0.0.7",
            "an IPv4 address mapped into IPv6 is itself"
        );
        assert_eq!(
            address_key("2001:db8:1:2:3:4:5:6".parse().unwrap()),
            "2001:db8:1:2::/64"
        );
    }

    #[test]
    fn one_attempt_per_pair_at_a_time() {
        let throttle = LoginThrottle::new(ThrottlePolicy::default());
        let a: IpAddr = "10.0.0.1".parse().unwrap();
        let b: IpAddr = "10.0.0.2".parse().unwrap();
        let first = throttle.begin("ann", a).unwrap();
        assert!(throttle.begin("ANN", a).is_none());
        assert!(throttle.begin("ann", b).is_some());
        assert!(throttle.begin("bob", a).is_some());
        drop(first);
        assert!(throttle.begin("ann", a).is_some());
    }
}
