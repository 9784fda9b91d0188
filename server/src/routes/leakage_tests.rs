//! `/api/leakage-tests`: steady-state leakage tests (case-drain flow against pump pressure,
//! Appendix C.1): upload, fit the leakage line, attach to a pump as its measured leakage.

use axum::{
    Json,
    extract::{Multipart, State, multipart::MultipartRejection},
    http::StatusCode,
    response::{IntoResponse, Response},
};
use pumpwatch_core::leakage::{LeakageFit, LeakageFitOptions, fit_leakage};
use serde::Serialize;

use crate::{
    auth::{Authorized, Upload, View, secret},
    db::{self, leakage_tests::LeakageTestRow},
    domain::{Serial, time},
    error::{ApiError, Problem},
    fleet,
    routes::{
        extract::Path,
        tests::{file_response, on_cpu},
        upload::{UploadForm, read_uploaded},
    },
    state::AppState,
};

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

#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct LeakageTest {
    pub id: i64,
    pub pump_id: i64,
    pub file_name: String,
    pub sha256: String,
    pub tested_at: String,
    pub oil_temperature_c: Option<f64>,
    /// The fitted line (R_slope, y_int, R², residuals per level; SI).
    #[schema(value_type = Object)]
    pub fit: LeakageFit,
    /// The line at the pump's reference pressure, m³/s.
    pub case_drain_ref_m3_s: f64,
    pub created_at: String,
    /// True for a repeated upload of the same file.
    pub duplicate: bool,
}

fn view(row: LeakageTestRow, duplicate: bool) -> Result<LeakageTest, ApiError> {
    Ok(LeakageTest {
        id: row.id,
        pump_id: row.pump_id,
        file_name: row.file_name,
        sha256: row.blob_sha256,
        tested_at: row.tested_at,
        oil_temperature_c: row.oil_temperature_c,
        fit: serde_json::from_str(&row.fit_json).map_err(|e| ApiError::Internal(e.into()))?,
        case_drain_ref_m3_s: row.case_drain_ref_m3_s,
        created_at: row.created_at,
        duplicate,
    })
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
    if pump.archived_at.is_some() {
        return Err(ApiError::validation(
            "serial",
            format!(
                "pump {} is archived: restore it before adding tests",
                pump.serial
            ),
        ));
    }
    let tested_at = match form.text("tested_at") {
        Some(t) => {
            time::to_text(time::parse_instant(t).map_err(|m| ApiError::validation("tested_at", m))?)
        }
        None => time::now_text(),
    };
    let oil = form.number("oil_temperature_c", "°C", (-40.0, 150.0))?;
    if form.text("read_options").is_some() {
        return Err(ApiError::validation(
            "read_options",
            "a leakage test is read as a table of pump pressure and case-drain flow; name its \
             columns in the header (`Pump pressure [bar]`, `Case drain [L/min]`)",
        ));
    }
    let (status, test) = store(
        &state,
        &pump,
        &form.file_name,
        form.bytes,
        &tested_at,
        oil,
        who.user_id(),
    )
    .await?;
    Ok((status, Json(test)).into_response())
}

/// Fit and store a leakage test for `pump` (the upload route and the demo come through here).
pub async fn store(
    state: &AppState,
    pump: &db::pumps::PumpRow,
    file_name: &str,
    bytes: axum::body::Bytes,
    tested_at: &str,
    oil: Option<f64>,
    user_id: i64,
) -> Result<(StatusCode, LeakageTest), ApiError> {
    let sha = secret::sha256_hex(&bytes);
    if let Some(existing) = db::leakage_tests::find_by_blob(&state.db, pump.id, &sha).await? {
        return Ok((StatusCode::OK, view(existing, true)?));
    }
    let options = pumpwatch_core::log::ReadOptions::for_leakage_fit();
    let log = read_uploaded(state, file_name.to_owned(), bytes.clone(), options).await?;
    let fit = on_cpu(state, move || {
        fit_leakage(&log, &LeakageFitOptions::default())
    })
    .await?
    .map_err(|e| ApiError::validation("file", e.to_string()))?;
    let summary = db::pump_health::fleet_row(&state.db, pump.id)
        .await?
        .ok_or_else(|| ApiError::missing("pump"))?;
    let reference = summary.reference_pressure_pa;
    let fit_json = serde_json::to_string(&fit).map_err(|e| ApiError::Internal(e.into()))?;
    let mut tx = state.db.begin().await?;
    db::blobs::put(&mut tx, &sha, &bytes).await?;
    let id = db::leakage_tests::insert(
        &mut tx,
        &db::leakage_tests::NewLeakageTest {
            pump_id: pump.id,
            blob_sha256: &sha,
            file_name,
            tested_at,
            oil_temperature_c: oil,
            r_slope_m3_s_pa: fit.r_slope_m3_s_pa,
            y_int_m3_s: fit.y_int_m3_s,
            r_squared: fit.r_squared,
            case_drain_ref_m3_s: fit.r_slope_m3_s_pa * reference + fit.y_int_m3_s,
            fit_json: &fit_json,
            uploaded_by: Some(user_id),
        },
    )
    .await?;
    let Some(id) = id else {
        tx.rollback().await?;
        let existing = db::leakage_tests::find_by_blob(&state.db, pump.id, &sha)
            .await?
            .ok_or_else(|| ApiError::missing("leakage test"))?;
        return Ok((StatusCode::OK, view(existing, true)?));
    };
    let queued = fleet::recompute(&mut tx, pump.id, &state.settings.alerts).await?;
    tx.commit().await?;
    if queued > 0 {
        state.job_queued.notify_waiters();
    }
    let row = db::leakage_tests::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("leakage test"))?;
    Ok((StatusCode::CREATED, view(row, false)?))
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
