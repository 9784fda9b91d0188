//! `POST /api/logs/inspect`: what `pumpwatch inspect` prints — channels, units, rate, duration,
//! pump frequencies, every step found and why any was rejected — and a decimated preview, for a
//! log that is not stored.

use axum::{
    Json,
    extract::{Multipart, State, multipart::MultipartRejection},
};
use pumpwatch_core::estimator::StepEstimator as _;
use pumpwatch_core::{
    assessment::{AnalysisConfig, AssessmentError, Cutoff, analyse},
    grid::Grid,
    log::{Channel, LogErrorKind},
    params::PumpParams,
    signal::min_max_buckets,
};

use crate::{
    auth::{Authorized, Upload},
    db,
    error::{ApiError, Problem},
    pipeline,
    routes::upload::{LogSummary, UploadForm},
    services::logs::read_uploaded,
    state::AppState,
};

pub use pumpwatch_wire::step_tests::{ChannelSeries, Inspection};

/// The form of `POST /api/logs/inspect` (multipart/form-data).
#[derive(Debug, utoipa::ToSchema)]
#[allow(dead_code)]
pub struct InspectForm {
    /// The log file.
    #[schema(format = Binary, value_type = String)]
    pub file: Vec<u8>,
    /// Analyse with this pump's type (its parameters and estimator grid); else MODEL.md's pump.
    pub serial: Option<String>,
    /// Shaft speed, rev/min.
    pub speed_rpm: Option<f64>,
    /// Read options, as for an upload.
    pub read_options: Option<String>,
    /// Sample rate, Hz, for logs without a time column.
    pub sample_rate_hz: Option<f64>,
    /// Preview buckets per channel (default 800).
    pub points: Option<usize>,
    /// A bench profile's id: read with its read options (instead of `read_options`).
    pub profile: Option<i64>,
    /// The 1-based block of a file of several (default: the profile's, else the first).
    pub block: Option<i64>,
}

/// Read and analyse a log without storing it.
#[utoipa::path(post, path = "/logs/inspect", tag = "tests",
    request_body(content = InspectForm, content_type = "multipart/form-data"),
    responses((status = 200, body = Inspection), (status = 422, body = Problem), (status = "4XX", body = Problem)))]
pub async fn inspect(
    State(state): State<AppState>,
    _: Authorized<Upload>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Json<Inspection>, ApiError> {
    let form = UploadForm::read_with(
        multipart,
        state.settings.max_upload_bytes,
        &["points", "profile", "block"],
    )
    .await?;
    let (params, grid) = match form.text("serial") {
        Some(serial) => {
            let pump = db::pumps::find_by_serial(&state.db, serial)
                .await?
                .ok_or_else(|| ApiError::validation("serial", format!("no pump {serial}")))?;
            let t = db::pump_types::find(&state.db, pump.pump_type_id)
                .await?
                .ok_or_else(|| ApiError::missing("pump type"))?;
            let grid = match t.active_estimator_id {
                Some(e) => pipeline::estimator(&state.db, &state.estimators, e)
                    .await?
                    .grid(),
                None => Grid::default(),
            };
            (pipeline::type_params(&t)?, grid)
        }
        None => (PumpParams::default(), Grid::default()),
    };
    let points = form.integer("points")?.map_or(Ok(800), |p| {
        usize::try_from(p)
            .ok()
            .filter(|p| (2..=crate::routes::simulate::MAX_POINTS).contains(p))
            .ok_or_else(|| ApiError::validation("points", "must be from 2 to 20000"))
    })?;
    let config = AnalysisConfig {
        speed_rpm: form.positive("speed_rpm", "rev/min")?,
        ..AnalysisConfig::default()
    };
    let (mut options, _profile) = form.profiled_read_options(&state).await?;
    options.required = vec![Channel::Ps];
    // A file of several blocks is looked at block by block: the first, unless one is chosen,
    // with the list of them in the summary.
    let log = match read_uploaded(
        &state,
        form.file_name.clone(),
        form.bytes.clone(),
        options.clone(),
    )
    .await
    {
        Err(ApiError::Log(e)) if matches!(e.kind, LogErrorKind::SeveralBlocks { .. }) => {
            options.block = Some(1);
            read_uploaded(&state, form.file_name.clone(), form.bytes.clone(), options).await?
        }
        other => other?,
    };
    let out = state
        .on_cpu(move || -> Result<Inspection, ApiError> {
            // A log too slowly sampled for the piston-frequency filter (a bench's 2 Hz catman
            // export) is still shown, unfiltered, and said so: nothing is stored here.
            let mut unfiltered = None;
            let analysis = match analyse(&log, &params, &grid, &config) {
                Err(e @ AssessmentError::SampleRateTooLow { .. }) => {
                    let mut raw = config.clone();
                    raw.filter.cutoff = Cutoff::Unfiltered;
                    unfiltered = Some(format!(
                        "{e}: shown unfiltered; such a log cannot be assessed"
                    ));
                    analyse(&log, &params, &grid, &raw)
                }
                other => other,
            }
            .map_err(|e| ApiError::validation("file", e.to_string()))?;
            let preview = log
                .channels
                .iter()
                .map(|c| {
                    let buckets =
                        min_max_buckets(&c.values, log.sample_rate_hz, 0, c.values.len(), points);
                    ChannelSeries::new(c.channel, buckets)
                })
                .collect();
            let mut summary = LogSummary::of(&log);
            summary.warnings.extend(unfiltered);
            Ok(Inspection {
                log: summary,
                steps_found: analysis.steps.len(),
                steps_usable: analysis.usable_steps(),
                analysis,
                preview,
            })
        })
        .await??;
    Ok(Json(out))
}
