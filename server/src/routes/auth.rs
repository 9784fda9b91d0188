//! `/api/auth`: signing in and out (a session cookie), and who am I.

use axum::{
    Json,
    extract::{ConnectInfo, State},
    http::{HeaderMap, HeaderValue, header},
    response::{IntoResponse, Response},
};
use std::net::SocketAddr;

use crate::{
    auth::{Authorized, CurrentUser, SESSION_COOKIE, View, extract::Credential, password, secret},
    db::sessions,
    domain::time,
    error::{ApiError, Problem},
    routes::extract::JsonObject,
    state::AppState,
};

pub use pumpwatch_wire::auth::{LoginRequest, SessionInfo};

/// Sign in: sets the `pumpwatch_session` cookie (HttpOnly, SameSite=Strict). Failed attempts are
/// limited per account and per address (429 with Retry-After).
#[utoipa::path(post, path = "/auth/login", tag = "auth", request_body = LoginRequest,
    responses((status = 200, body = SessionInfo), (status = 401, body = Problem),
              (status = 429, body = Problem), (status = "4XX", body = Problem)))]
pub async fn login(
    State(state): State<AppState>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    JsonObject(body): JsonObject<LoginRequest>,
) -> Result<Response, ApiError> {
    let addr = Some(peer.ip());
    if let Err(wait) = state.login_limiter.check(&body.username, addr) {
        return Err(ApiError::TooMany {
            message: format!("too many failed sign-ins: try again in {wait} s"),
            retry_after_s: Some(wait),
        });
    }
    let found = crate::db::users::credentials(&state.db, &body.username).await?;
    // Verify against a real hash even for an unknown name, so timing does not tell names apart.
    let (ok, user) = match found {
        Some(c) if c.user.disabled_at.is_none() => {
            let hash = c.password_hash.clone();
            let pw = body.password.clone();
            let ok = tokio::task::spawn_blocking(move || password::verify(&pw, &hash))
                .await
                .unwrap_or(false);
            (ok, Some(c.user))
        }
        _ => {
            let pw = body.password.clone();
            let _ = tokio::task::spawn_blocking(move || password::verify(&pw, &DUMMY_HASH)).await;
            (false, None)
        }
    };
    let Some(user) = user.filter(|_| ok) else {
        state.login_limiter.failed(&body.username, addr);
        return Err(ApiError::Unauthenticated(
            "wrong username or password".into(),
        ));
    };
    state.login_limiter.succeeded(&body.username);
    let token = secret::random_hex(32);
    let csrf = secret::random_hex(16);
    let lifetime = state.settings.session_lifetime;
    let expires = chrono::Utc::now()
        + chrono::Duration::from_std(lifetime).unwrap_or(chrono::Duration::hours(12));
    let expires_at = time::to_text(expires);
    sessions::insert(
        &state.db,
        &secret::sha256_hex(token.as_bytes()),
        &csrf,
        user.id,
        &expires_at,
    )
    .await?;
    let _ = sessions::delete_expired(&state.db, &time::now_text()).await;
    let cookie = format!(
        "{SESSION_COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/; Max-Age={}",
        lifetime.as_secs()
    );
    let mut response = Json(SessionInfo {
        user,
        csrf_token: Some(csrf),
        expires_at: Some(expires_at),
        authenticated_by: "session".into(),
    })
    .into_response();
    response.headers_mut().insert(
        header::SET_COOKIE,
        HeaderValue::from_str(&cookie).map_err(|e| ApiError::Internal(e.into()))?,
    );
    Ok(response)
}

/// A real argon2 hash of a random password, verified when the username is unknown.
static DUMMY_HASH: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    password::hash(&secret::random_hex(16)).expect("hashing a random password")
});

/// Sign out: ends the session and clears the cookie.
#[utoipa::path(post, path = "/auth/logout", tag = "auth",
    responses((status = 204), (status = "4XX", body = Problem)))]
pub async fn logout(
    State(state): State<AppState>,
    who: Authorized<View>,
) -> Result<Response, ApiError> {
    if let Credential::Session { session_id, .. } = who.current.credential {
        sessions::delete(&state.db, session_id).await?;
    }
    let mut headers = HeaderMap::new();
    headers.insert(
        header::SET_COOKIE,
        HeaderValue::from_static(
            "pumpwatch_session=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0",
        ),
    );
    Ok((axum::http::StatusCode::NO_CONTENT, headers).into_response())
}

/// Who is signed in.
#[utoipa::path(get, path = "/auth/me", tag = "auth",
    responses((status = 200, body = SessionInfo), (status = "4XX", body = Problem)))]
pub async fn me(current: CurrentUser, _: Authorized<View>) -> Json<SessionInfo> {
    let (csrf_token, by) = match current.credential {
        Credential::Session { csrf_token, .. } => (Some(csrf_token), "session"),
        Credential::Token { .. } => (None, "token"),
    };
    Json(SessionInfo {
        user: current.user,
        csrf_token,
        expires_at: None,
        authenticated_by: by.to_owned(),
    })
}
