//! `/api/leakage-tests`: steady-state leakage tests (case-drain flow against pump pressure,
//! Appendix C.1): upload, fit the leakage line, attach to a pump as its measured leakage.

use crate::{
    auth::{Authorized, Upload, View},
    db,
    domain::Serial,
    error::{ApiError, Problem},
    routes::{extract::Path, file_response, upload::UploadForm},
    services::leakage_tests::{self, view},
    state::AppState,
};
use axum::{
    Json,
    extract::{Multipart, State, multipart::MultipartRejection},
    http::StatusCode,
    response::{IntoResponse, Response},
};

pub use crate::services::leakage_tests::LeakageTest;

/// The form of `POST /api/leakage-tests` (multipart/form-data).
#[derive(Debug, utoipa::ToSchema)]
#[allow(dead_code)]
pub struct LeakageUploadForm {
    /// A table of pump pressure and case-drain flow (one row per level), or a log of plateaus.
    #[schema(format = Binary, value_type = String)]
    pub file: Vec<u8>,
    pub serial: String,
    pub tested_at: Option<String>,
    pub oil_temperature_c: Option<f64>,
}

/// Upload a steady-state leakage test for a pump and fit its leakage line.
#[utoipa::path(post, path = "/leakage-tests", tag = "leakage tests",
    request_body(content = LeakageUploadForm, content_type = "multipart/form-data"),
    responses((status = 201, body = LeakageTest), (status = 200, body = LeakageTest),
              (status = 422, body = Problem), (status = "4XX", body = Problem)))]
pub async fn upload(
    State(state): State<AppState>,
    who: Authorized<Upload>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    let form = UploadForm::read(multipart, state.settings.max_upload_bytes).await?;
    let serial = form
        .text("serial")
        .ok_or_else(|| ApiError::validation("serial", "give the pump's serial"))?;
    let serial = Serial::parse(serial).map_err(|m| ApiError::validation("serial", m))?;
    let pump = db::pumps::find_by_serial(&state.db, serial.as_str())
        .await?
        .ok_or_else(|| ApiError::validation("serial", format!("no pump {}", serial.as_str())))?;
    crate::routes::upload::open_for_tests(&pump)?;
    let tested_at = form.tested_at()?;
    let oil = form.number("oil_temperature_c", "°C", (-40.0, 150.0))?;
    if form.text("read_options").is_some() {
        return Err(ApiError::validation(
            "read_options",
            "a leakage test is read as a table of pump pressure and case-drain flow; name its \
             columns in the header (`Pump pressure [bar]`, `Case drain [L/min]`)",
        ));
    }
    let test = leakage_tests::store(
        &state,
        &pump,
        &form.file_name,
        form.bytes,
        &tested_at,
        oil,
        who.user_id(),
    )
    .await?;
    let status = if test.duplicate {
        StatusCode::OK
    } else {
        StatusCode::CREATED
    };
    Ok((status, Json(test)).into_response())
}

#[utoipa::path(get, path = "/leakage-tests/{id}", tag = "leakage tests",
    params(("id" = i64, Path, description = "leakage test id")),
    responses((status = 200, body = LeakageTest), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<LeakageTest>, ApiError> {
    let row = db::leakage_tests::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("leakage test {id}")))?;
    Ok(Json(view(row, false)?))
}

/// The original file of a leakage test.
#[utoipa::path(get, path = "/leakage-tests/{id}/file", tag = "leakage tests",
    params(("id" = i64, Path, description = "leakage test id")),
    responses((status = 200, content_type = "application/octet-stream", body = Vec<u8>),
              (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn file(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    let row = db::leakage_tests::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("leakage test {id}")))?;
    let bytes = db::blobs::get(&state.db, &row.blob_sha256)
        .await?
        .ok_or_else(|| ApiError::missing("the file"))?;
    Ok(file_response(bytes, &row.file_name, &row.blob_sha256))
}
