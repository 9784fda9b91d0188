//! `/api/tokens`: a user's own API tokens for REST clients: created (shown once), listed,
//! revoked.

use axum::{Json, extract::State, http::StatusCode};
use serde::{Deserialize, Serialize};

use crate::{
    auth::{Authorized, View, secret},
    db::api_tokens::{self, ApiToken},
    domain::time,
    error::{ApiError, Problem},
    routes::extract::{JsonObject, Path},
    state::AppState,
};

#[derive(Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewToken {
    /// What the token is for ("test bench 3").
    pub name: String,
}

#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct CreatedToken {
    #[serde(flatten)]
    pub info: ApiToken,
    /// The token: send as `Authorization: Bearer <token>`. Shown only now; stored hashed.
    pub token: String,
}

/// Create a token for yourself.
#[utoipa::path(post, path = "/tokens", tag = "tokens", request_body = NewToken,
    responses((status = 201, body = CreatedToken), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    who: Authorized<View>,
    JsonObject(body): JsonObject<NewToken>,
) -> Result<(StatusCode, Json<CreatedToken>), ApiError> {
    let name = crate::routes::checked_name("name", &body.name)?;
    let token = secret::new_api_token();
    let info = api_tokens::insert(
        &state.db,
        who.user_id(),
        name,
        &secret::sha256_hex(token.as_bytes()),
    )
    .await?;
    Ok((StatusCode::CREATED, Json(CreatedToken { info, token })))
}

/// Your tokens (not the tokens themselves).
#[utoipa::path(get, path = "/tokens", tag = "tokens",
    responses((status = 200, body = Vec<ApiToken>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    who: Authorized<View>,
) -> Result<Json<Vec<ApiToken>>, ApiError> {
    Ok(Json(
        api_tokens::list_for_user(&state.db, who.user_id()).await?,
    ))
}

/// Revoke one of your tokens: it stops working at once.
#[utoipa::path(delete, path = "/tokens/{id}", tag = "tokens",
    params(("id" = i64, Path, description = "token id")),
    responses((status = 204), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn revoke(
    State(state): State<AppState>,
    who: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<StatusCode, ApiError> {
    if api_tokens::revoke(&state.db, who.user_id(), id, &time::now_text()).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::missing(format!("token {id}")))
    }
}
