//! Leakage tests: fitting a steady-state leakage table (Appendix C.1) and storing it as the
//! pump's measured leakage, its health recomputed in the same transaction.

use pumpwatch_core::leakage::{LeakageFit, LeakageFitOptions, fit_leakage};
use serde::Serialize;

use crate::{
    auth::secret,
    db::{self, leakage_tests::LeakageTestRow},
    error::ApiError,
    fleet,
    services::logs,
    state::AppState,
};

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

/// A stored leakage test as the API shows it.
pub fn view(row: LeakageTestRow, duplicate: bool) -> Result<LeakageTest, ApiError> {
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

/// Fit and store a leakage test for `pump` (the upload route and the demo come through here);
/// a file already stored for the pump answers the stored test with `duplicate` set.
pub async fn store(
    state: &AppState,
    pump: &db::pumps::PumpRow,
    file_name: &str,
    bytes: axum::body::Bytes,
    tested_at: &str,
    oil: Option<f64>,
    user_id: i64,
) -> Result<LeakageTest, ApiError> {
    let sha = secret::sha256_hex(&bytes);
    if let Some(existing) = db::leakage_tests::find_by_blob(&state.db, pump.id, &sha).await? {
        return view(existing, true);
    }
    let options = pumpwatch_core::log::ReadOptions::for_leakage_fit();
    let log = logs::read_uploaded(state, file_name.to_owned(), bytes.clone(), options).await?;
    let fit = state
        .on_cpu(move || fit_leakage(&log, &LeakageFitOptions::default()))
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
        return view(existing, true);
    };
    let queued = fleet::recompute(&mut tx, pump.id, &state.settings.alerts).await?;
    tx.commit().await?;
    if queued > 0 {
        state.job_queued.notify_waiters();
    }
    let row = db::leakage_tests::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("leakage test"))?;
    view(row, false)
}
