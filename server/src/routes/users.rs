//! `/api/users`: accounts, for admins.

use axum::{Json, extract::State, http::StatusCode};

use crate::{
    auth::{Admin, Authorized, password},
    db::{
        sessions,
        users::{self, User},
    },
    domain::Role,
    error::{ApiError, Problem},
    routes::extract::{JsonObject, Path},
    state::AppState,
};

pub use pumpwatch_wire::auth::{NewUser, UserChange};

fn check_username(name: &str) -> Result<(), ApiError> {
    let ok = (1..=64).contains(&name.chars().count())
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || "._-@".contains(c));
    if ok {
        Ok(())
    } else {
        Err(ApiError::validation(
            "username",
            "must be 1–64 letters, digits or . _ - @",
        ))
    }
}

#[utoipa::path(get, path = "/users", tag = "users",
    responses((status = 200, body = Vec<User>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<Admin>,
) -> Result<Json<Vec<User>>, ApiError> {
    Ok(Json(users::list(&state.db).await?))
}

#[utoipa::path(post, path = "/users", tag = "users", request_body = NewUser,
    responses((status = 201, body = User), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    _: Authorized<Admin>,
    JsonObject(body): JsonObject<NewUser>,
) -> Result<(StatusCode, Json<User>), ApiError> {
    check_username(&body.username)?;
    password::check_new(&body.password).map_err(|m| ApiError::validation("password", m))?;
    let hash = password::hash(&body.password)?;
    let id = users::insert(&state.db, &body.username, body.role, &hash)
        .await?
        .ok_or_else(|| ApiError::conflict("username", format!("{:?} is taken", body.username)))?;
    let user = users::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("user"))?;
    Ok((StatusCode::CREATED, Json(user)))
}

#[utoipa::path(patch, path = "/users/{id}", tag = "users", request_body = UserChange,
    params(("id" = i64, Path, description = "user id")),
    responses((status = 200, body = User), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn update(
    State(state): State<AppState>,
    who: Authorized<Admin>,
    Path(id): Path<i64>,
    JsonObject(body): JsonObject<UserChange>,
) -> Result<Json<User>, ApiError> {
    if id == who.user_id()
        && (body.disabled == Some(true) || body.role.is_some_and(|r| r != Role::Admin))
    {
        return Err(ApiError::validation(
            "role",
            "an admin cannot disable or demote themselves (another admin can)",
        ));
    }
    let hash = match &body.password {
        Some(p) => {
            password::check_new(p).map_err(|m| ApiError::validation("password", m))?;
            Some(password::hash(p)?)
        }
        None => None,
    };
    if !users::update(&state.db, id, body.role, hash.as_deref(), body.disabled).await? {
        return Err(ApiError::missing(format!("user {id}")));
    }
    if hash.is_some() || body.disabled == Some(true) {
        sessions::delete_for_user(&state.db, id).await?;
    }
    let user = users::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("user"))?;
    Ok(Json(user))
}
