//! `/api/auth`: signing in and out (a session cookie), and who am I.

use crate::{
    auth::{
        Authorized, CurrentUser, SESSION_COOKIE, View, client_addr::ClientAddr,
        extract::Credential, password, rate_limit::Verdict, secret,
    },
    db::sessions,
    domain::time,
    error::{ApiError, Problem},
    routes::extract::JsonObject,
    state::AppState,
};
use axum::{
    Json,
    extract::State,
    http::{HeaderMap, HeaderValue, header},
    response::{IntoResponse, Response},
};

pub use pumpwatch_wire::auth::{LoginRequest, SessionInfo};

/// Sign in: sets the `pumpwatch_session` cookie (HttpOnly, SameSite=Strict). Failed attempts
/// slow their source down: after a few failures of an account from one address, or many from
/// one address, attempts from there wait a delay that doubles with each failure (429 with
/// Retry-After); after many failures of an account from anywhere, its sign-ins are answered a
/// few seconds late, never refused.
#[utoipa::path(post, path = "/auth/login", tag = "auth", request_body = LoginRequest,
    responses((status = 200, body = SessionInfo), (status = 401, body = Problem),
              (status = 429, body = Problem), (status = "4XX", body = Problem)))]
pub async fn login(
    State(state): State<AppState>,
    ClientAddr(client): ClientAddr,
    JsonObject(body): JsonObject<LoginRequest>,
) -> Result<Response, ApiError> {
    let throttle = &state.login_throttle;
    let Some(attempt) = throttle.begin(&body.username, client) else {
        return Err(ApiError::TooMany {
            message: "a sign-in of this account from this address is being checked: try again \
                      in 1 s"
                .into(),
            retry_after_s: Some(1),
        });
    };
    match throttle.check(&state.db, &attempt).await? {
        Verdict::Refuse { scope, retry_after } => {
            let wait = retry_after.as_secs_f64().ceil().max(1.0) as u64;
            tracing::warn!(account = %attempt.account, address = %client, retry_after_s = wait,
                by = scope.as_str(), "sign-in refused: too many failures");
            return Err(ApiError::TooMany {
                message: format!("too many failed sign-ins: try again in {wait} s"),
                retry_after_s: Some(wait),
            });
        }
        Verdict::Proceed { hold } if !hold.is_zero() => {
            tracing::warn!(account = %attempt.account, address = %client,
                hold_ms = hold.as_millis() as u64, "sign-in held: many failures of the account");
            tokio::time::sleep(hold).await;
        }
        Verdict::Proceed { .. } => {}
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
        let counts = throttle.failed(&state.db, &attempt).await?;
        tracing::warn!(account = %attempt.account, address = %client,
            failures_of_pair = counts.pair.failures, failures_of_address = counts.address.failures,
            failures_of_account = counts.account.failures, "failed sign-in");
        return Err(ApiError::Unauthenticated(
            "wrong username or password".into(),
        ));
    };
    throttle.succeeded(&state.db, &attempt).await?;
    drop(attempt);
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
