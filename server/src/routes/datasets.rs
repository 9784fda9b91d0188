//! `/api/datasets`: the training sets jobs made.

use axum::{Json, extract::State};

use crate::{
    auth::{Authorized, View},
    db::{self, datasets::DatasetRow},
    error::{ApiError, Problem},
    state::AppState,
};

#[utoipa::path(get, path = "/datasets", tag = "estimators",
    responses((status = 200, body = Vec<DatasetRow>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
) -> Result<Json<Vec<DatasetRow>>, ApiError> {
    Ok(Json(db::datasets::list(&state.db).await?))
}
