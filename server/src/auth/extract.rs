//! The extractors: [`CurrentUser`] (whoever is signed in, by cookie or bearer token) and
//! [`Authorized<A>`] (a user whose role may take action `A`).
//!
//! CSRF: a cookie-authenticated request that changes state (any method but GET, HEAD, OPTIONS)
//! must show it comes from our own pages: `Sec-Fetch-Site: same-origin` (every current browser
//! sends it), an `Origin` equal to the request's host, or the session's CSRF token in
//! `X-CSRF-Token`. Bearer-token requests carry no ambient credential and need none of this.

use std::marker::PhantomData;

use axum::{
    extract::FromRequestParts,
    http::{HeaderMap, Method, header, request::Parts},
};

use super::{Access, AuthState, secret};
use crate::{
    db::{api_tokens, sessions, users::User},
    domain::time,
    error::ApiError,
};

/// The session cookie's name.
pub const SESSION_COOKIE: &str = "pumpwatch_session";
/// Header carrying the session's CSRF token.
pub const CSRF_HEADER: &str = "x-csrf-token";

/// How the request proved who it is.
#[derive(Debug, Clone)]
pub enum Credential {
    Session { session_id: i64, csrf_token: String },
    Token { token_id: i64 },
}

/// The signed-in user.
#[derive(Debug, Clone)]
pub struct CurrentUser {
    pub user: User,
    pub credential: Credential,
}

impl CurrentUser {
    pub fn id(&self) -> i64 {
        self.user.id
    }
}

impl<S: AuthState> FromRequestParts<S> for CurrentUser {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        if let Some(current) = parts.extensions.get::<CurrentUser>() {
            return Ok(current.clone());
        }
        let current = authenticate(parts, state).await?;
        parts.extensions.insert(current.clone());
        Ok(current)
    }
}

/// Whether this request is the one to write `token_id`'s last use at `minute`: the first of this
/// process to ask for that minute.
fn claim_minute(
    claims: &std::sync::Mutex<std::collections::HashMap<i64, String>>,
    token_id: i64,
    minute: &str,
) -> bool {
    let mut minutes = claims.lock().expect("token minutes");
    if minutes.get(&token_id).is_some_and(|m| m == minute) {
        return false;
    }
    // Claims of earlier minutes are spent: keep the map as small as the tokens in use.
    if minutes.len() > 10_000 {
        minutes.retain(|_, m| m == minute);
    }
    minutes.insert(token_id, minute.to_owned());
    true
}

async fn authenticate(parts: &Parts, state: &impl AuthState) -> Result<CurrentUser, ApiError> {
    if let Some(value) = parts.headers.get(header::AUTHORIZATION) {
        let token = value.to_str().ok().and_then(bearer_token).ok_or_else(|| {
            ApiError::Unauthenticated("the Authorization header must be `Bearer <token>`".into())
        })?;
        let found =
            api_tokens::find_live(state.db(), &secret::sha256_hex(token.as_bytes())).await?;
        let Some(found) = found else {
            return Err(ApiError::Unauthenticated(
                "the API token is unknown or revoked".into(),
            ));
        };
        // Last use to the minute: a write per request would serialise every reader on SQLite's one
        // writer. And once per minute per process: the requests that read the old minute together
        // would each write it otherwise, queueing for the writer (and on SQLite each commit makes
        // the fleet's kept rows be read again).
        let now = time::now_text();
        let minute = now.get(..16).unwrap_or(&now);
        if found
            .last_used_at
            .as_deref()
            .is_none_or(|last| last.get(..16) != Some(minute))
            && claim_minute(state.token_minutes(), found.token_id, minute)
            && let Err(e) = api_tokens::touch(state.db(), found.token_id, &now).await
        {
            // Unclaimed, so the next request tries again.
            state
                .token_minutes()
                .lock()
                .expect("token minutes")
                .remove(&found.token_id);
            return Err(e.into());
        }
        return Ok(CurrentUser {
            user: found.user,
            credential: Credential::Token {
                token_id: found.token_id,
            },
        });
    }
    let Some(token) = cookie(&parts.headers, SESSION_COOKIE) else {
        return Err(ApiError::Unauthenticated(
            "sign in (POST /api/auth/login) or send `Authorization: Bearer <token>`".into(),
        ));
    };
    let found = sessions::find_live(
        state.db(),
        &secret::sha256_hex(token.as_bytes()),
        &time::now_text(),
    )
    .await?
    .ok_or_else(|| ApiError::Unauthenticated("the session has expired: sign in again".into()))?;
    if !is_safe(&parts.method) && !same_origin(&parts.headers, &found.csrf_token) {
        return Err(ApiError::Forbidden(
            "a request that changes data must come from PumpWatch's own pages (Origin or \
             Sec-Fetch-Site), or carry the session's X-CSRF-Token"
                .into(),
        ));
    }
    Ok(CurrentUser {
        user: found.user,
        credential: Credential::Session {
            session_id: found.session_id,
            csrf_token: found.csrf_token,
        },
    })
}

/// The token of `Bearer <token>`: the scheme's name in any case (RFC 9110 §11.1), one or more
/// spaces, a token that is not empty.
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.split_once(' ')?;
    let token = token.trim_matches(' ');
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

fn is_safe(method: &Method) -> bool {
    matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS)
}

fn same_origin(headers: &HeaderMap, csrf_token: &str) -> bool {
    let get = |name: &str| headers.get(name).and_then(|v| v.to_str().ok());
    if get(CSRF_HEADER).is_some_and(|t| t == csrf_token) {
        return true;
    }
    if let Some(site) = get("sec-fetch-site") {
        return site == "same-origin";
    }
    match (get("origin"), get("host")) {
        (Some(origin), Some(host)) => origin
            .split_once("://")
            .is_some_and(|(_, authority)| authority == host),
        _ => false,
    }
}

/// The value of cookie `name` in the request's `Cookie` headers.
pub fn cookie<'a>(headers: &'a HeaderMap, name: &str) -> Option<&'a str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|pair| pair.trim().split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v)
}

/// A user allowed to take action `A`.
#[derive(Debug, Clone)]
pub struct Authorized<A: Access> {
    pub current: CurrentUser,
    _access: PhantomData<A>,
}

impl<A: Access> Authorized<A> {
    pub fn user(&self) -> &User {
        &self.current.user
    }

    pub fn user_id(&self) -> i64 {
        self.current.user.id
    }
}

impl<A: Access, S: AuthState> FromRequestParts<S> for Authorized<A> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        let current = CurrentUser::from_request_parts(parts, state).await?;
        if !A::ROLES.contains(&current.user.role) {
            return Err(ApiError::Forbidden(format!(
                "a {} may not {}",
                current.user.role,
                A::ACTION
            )));
        }
        Ok(Self {
            current,
            _access: PhantomData,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tokens_last_use_is_claimed_once_per_minute() {
        let claims = std::sync::Mutex::default();
        assert!(claim_minute(&claims, 1, "2026-12-20T00:07"));
        assert!(!claim_minute(&claims, 1, "2026-12-20T00:07"));
        assert!(
            claim_minute(&claims, 2, "2026-12-20T00:07"),
            "each token its own"
        );
        assert!(claim_minute(&claims, 1, "2026-12-20T00:08"));
        assert!(!claim_minute(&claims, 1, "2026-12-20T00:08"));
    }

    fn headers(pairs: &[(&'static str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.append(*k, v.parse().unwrap());
        }
        h
    }

    #[test]
    fn the_bearer_scheme_is_read_in_any_case() {
        for value in ["Bearer abc", "bearer abc", "BEARER abc", "bEaReR   abc "] {
            assert_eq!(bearer_token(value), Some("abc"), "{value}");
        }
        for value in ["Bearer", "Bearer ", "Basic abc", "Bearerabc", "Token abc"] {
            assert_eq!(bearer_token(value), None, "{value}");
        }
    }

    #[test]
    fn cookies_are_found_among_others() {
        let h = headers(&[("cookie", "a=1; pumpwatch_session=abc"), ("cookie", "b=2")]);
        assert_eq!(cookie(&h, SESSION_COOKIE), Some("abc"));
        assert_eq!(cookie(&h, "b"), Some("2"));
        assert_eq!(cookie(&h, "c"), None);
    }

    #[test]
    fn csrf_rules() {
        assert!(same_origin(
            &headers(&[("sec-fetch-site", "same-origin")]),
            "t"
        ));
        assert!(!same_origin(
            &headers(&[("sec-fetch-site", "cross-site")]),
            "t"
        ));
        assert!(same_origin(
            &headers(&[
                ("origin", "http://127.0.0.1:8080"),
                ("host", "127.0.0.1:8080")
            ]),
            "t"
        ));
        assert!(!same_origin(
            &headers(&[
                ("origin", "http://evil.example"),
                ("host", "127.0.0.1:8080")
            ]),
            "t"
        ));
        assert!(same_origin(&headers(&[("x-csrf-token", "t")]), "t"));
        assert!(!same_origin(&headers(&[("x-csrf-token", "u")]), "t"));
        assert!(!same_origin(&HeaderMap::new(), "t"));
    }
}
