//! `/api/tests`: step-test logs — upload (stored exactly as sent, assessed by a job), and
//! everything a test page shows: the channels decimated for plotting, spectra, step windows,
//! estimates, the simulated response of the estimated pump, and the original file.

use axum::{
    Json,
    extract::{Multipart, State, multipart::MultipartRejection},
    http::{StatusCode, header},
    response::{IntoResponse, Response},
};
use pumpwatch_core::estimator::StepEstimator as _;
use pumpwatch_core::{
    assessment::Assessment,
    dataset::{DatasetConfig, simulate_sample},
    grid::Grid,
    log::Channel,
    params::Factors,
    signal::min_max_buckets,
};
use serde::Deserialize;
use std::sync::Arc;

use crate::{
    auth::{Authorized, Upload, View},
    db::{self, step_tests::StepTestRow},
    domain::Serial,
    error::{ApiError, Problem},
    pipeline::{self, Analysed, TestInputs},
    routes::{
        extract::{Path, Query},
        file_response,
        upload::UploadForm,
    },
    services::step_tests::{self, NewUpload, assessment_view},
    state::AppState,
};

pub use pumpwatch_wire::step_tests::{
    AssessmentView, ChannelSeries, Channels, Simulated, Spectra, StepTest, Steps, Uploaded,
};

/// The form of `POST /api/tests` (multipart/form-data).
#[derive(Debug, utoipa::ToSchema)]
#[allow(dead_code)]
pub struct TestUploadForm {
    /// The log file, as the DAQ exported it.
    #[schema(format = Binary, value_type = String)]
    pub file: Vec<u8>,
    /// The pump's serial number (or `pump_id`).
    pub serial: Option<String>,
    pub pump_id: Option<i64>,
    /// When the test was run: RFC 3339, or a date (default: now).
    pub tested_at: Option<String>,
    pub operator: Option<String>,
    /// Oil temperature during the test, °C.
    pub oil_temperature_c: Option<f64>,
    /// Shaft speed, rev/min (default: the log's speed channel, else the ripple line).
    pub speed_rpm: Option<f64>,
    /// How to read the log: a JSON list of column mappings, or an object of read options, as
    /// `pumpwatch inspect --mapping` takes them.
    pub read_options: Option<String>,
    /// Sample rate, Hz, for logs without a time column.
    pub sample_rate_hz: Option<f64>,
    /// A bench profile's id: the log is read with its read options (instead of
    /// `read_options`), and takes its oil temperature and speed unless these are given; the
    /// test records the profile and its version.
    pub profile: Option<i64>,
    /// The 1-based block of a file of several (beats the profile's or the read options').
    pub block: Option<i64>,
}

/// Upload a step-test log: it is read at once (a file the reader rejects gets a 422 with its
/// line, column and channel, and nothing is stored), stored exactly as sent with its SHA-256,
/// and an assessment job is queued with the pump type's active estimator. The same bytes again
/// for the same pump answer 200 with the existing test.
#[utoipa::path(post, path = "/tests", tag = "tests",
    request_body(content = TestUploadForm, content_type = "multipart/form-data"),
    responses((status = 201, body = Uploaded), (status = 200, description = "a repeated upload", body = Uploaded),
              (status = 413, body = Problem), (status = 422, body = Problem), (status = "4XX", body = Problem)))]
pub async fn upload(
    State(state): State<AppState>,
    who: Authorized<Upload>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    let form = UploadForm::read_with(
        multipart,
        state.settings.max_upload_bytes,
        &crate::routes::upload::PROFILE_FIELDS,
    )
    .await?;
    let pump = match (form.text("serial"), form.integer("pump_id")?) {
        (serial, Some(id)) => {
            let pump = db::pumps::find(&state.db, id)
                .await?
                .ok_or_else(|| ApiError::validation("pump_id", format!("no pump {id}")))?;
            // Both given: they must name the same pump (a test filed under the wrong serial
            // would be hard to find and to undo).
            if let Some(serial) = serial {
                let serial =
                    Serial::parse(serial).map_err(|m| ApiError::validation("serial", m))?;
                if serial.as_str() != pump.serial {
                    return Err(ApiError::validation(
                        "serial",
                        format!(
                            "names pump {}, but pump_id {id} is pump {}: give one of them",
                            serial.as_str(),
                            pump.serial
                        ),
                    ));
                }
            }
            pump
        }
        (Some(serial), None) => {
            let serial = Serial::parse(serial).map_err(|m| ApiError::validation("serial", m))?;
            db::pumps::find_by_serial(&state.db, serial.as_str())
                .await?
                .ok_or_else(|| {
                    ApiError::validation(
                        "serial",
                        format!(
                            "no pump {}: register it first (POST /api/pumps)",
                            serial.as_str()
                        ),
                    )
                })?
        }
        (None, None) => {
            return Err(ApiError::validation(
                "serial",
                "give the pump's `serial` (or `pump_id`)",
            ));
        }
    };
    crate::routes::upload::open_for_tests(&pump)?;
    let tested_at = form.tested_at()?;
    let operator = form.text("operator").unwrap_or_default().to_owned();
    if operator.chars().count() > 100 {
        return Err(ApiError::validation(
            "operator",
            "must be at most 100 characters",
        ));
    }
    let (options, profile) = form.profiled_read_options(&state).await?;
    // The bench's oil temperature and speed, from its profile, unless the upload says.
    let oil = form
        .number("oil_temperature_c", "°C", (-40.0, 150.0))?
        .or(profile.as_ref().and_then(|p| p.profile.oil_temperature_c));
    let speed = form
        .positive("speed_rpm", "rev/min")?
        .or(profile.as_ref().and_then(|p| p.profile.speed_rpm));
    let uploaded = step_tests::store(
        &state,
        &pump,
        NewUpload {
            file_name: form.file_name,
            bytes: form.bytes,
            tested_at,
            operator,
            oil_temperature_c: oil,
            speed_rpm: speed,
            options,
            profile: profile.map(|p| (p.id, p.version)),
        },
        who.user_id(),
    )
    .await?;
    let status = if uploaded.duplicate {
        StatusCode::OK
    } else {
        StatusCode::CREATED
    };
    Ok((status, Json(uploaded)).into_response())
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct TestListQuery {
    /// The pump's tests.
    pub pump_id: i64,
}

/// A pump's tests, oldest first, each with its newest assessment.
#[utoipa::path(get, path = "/tests", tag = "tests", params(TestListQuery),
    responses((status = 200, body = Vec<StepTest>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
    Query(q): Query<TestListQuery>,
) -> Result<Json<Vec<StepTest>>, ApiError> {
    if db::pumps::find(&state.db, q.pump_id).await?.is_none() {
        return Err(ApiError::missing(format!("pump {}", q.pump_id)));
    }
    let mut out = Vec::new();
    for row in db::step_tests::list_for_pump(&state.db, q.pump_id).await? {
        out.push(step_tests::view(&state, row).await?);
    }
    Ok(Json(out))
}

async fn find_test(state: &AppState, id: i64) -> Result<StepTestRow, ApiError> {
    db::step_tests::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("test {id}")))
}

#[utoipa::path(get, path = "/tests/{id}", tag = "tests",
    params(("id" = i64, Path, description = "test id")),
    responses((status = 200, body = StepTest), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<StepTest>, ApiError> {
    let row = find_test(&state, id).await?;
    Ok(Json(step_tests::view(&state, row).await?))
}

/// Every assessment of a test, newest first (re-assessments keep the old ones).
#[utoipa::path(get, path = "/tests/{id}/assessments", tag = "tests",
    params(("id" = i64, Path, description = "test id")),
    responses((status = 200, body = Vec<AssessmentView>), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn assessments(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<Vec<AssessmentView>>, ApiError> {
    find_test(&state, id).await?;
    let rows = db::assessments::list_for_test(&state.db, id).await?;
    Ok(Json(
        rows.into_iter()
            .map(assessment_view)
            .collect::<Result<_, _>>()?,
    ))
}

/// The original file, byte for byte.
#[utoipa::path(get, path = "/tests/{id}/file", tag = "tests",
    params(("id" = i64, Path, description = "test id")),
    responses((status = 200, content_type = "application/octet-stream", body = Vec<u8>),
              (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn file(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    let row = find_test(&state, id).await?;
    let bytes = db::blobs::get(&state.db, &row.blob_sha256)
        .await?
        .ok_or_else(|| ApiError::missing(format!("the file of test {id}")))?;
    Ok(file_response(bytes, &row.file_name, &row.blob_sha256))
}

async fn inputs_and_grid(state: &AppState, id: i64) -> Result<(TestInputs, Grid), ApiError> {
    find_test(state, id).await?;
    let inputs = pipeline::test_inputs(&state.db, id).await?;
    let grid = match inputs.pump_type.active_estimator_id {
        Some(e) => pipeline::estimator(&state.db, &state.estimators, e)
            .await?
            .grid(),
        None => Grid::default(),
    };
    Ok((inputs, grid))
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ChannelQuery {
    /// Start of the span, s (default: the log's start).
    pub from_s: Option<f64>,
    /// End of the span, s (default: its end).
    pub to_s: Option<f64>,
    /// Buckets (min/max pairs) per channel, 2–20 000 (default 1000).
    #[param(schema_with = points_schema)]
    pub points: Option<usize>,
    /// The zero-phase low-pass filtered signals instead of the raw ones.
    #[serde(default)]
    pub filtered: bool,
    /// Every sample of the span, not decimated (at most 2 000 000).
    #[serde(default)]
    pub full: bool,
    /// With `filtered`: the raw channels' buckets too, in `raw` (one request for a chart of
    /// both).
    #[serde(default)]
    pub with_raw: bool,
}

/// Buckets per channel a decimated read may ask for.
const POINTS: std::ops::RangeInclusive<usize> = 2..=20_000;

/// `points` in the OpenAPI document, from the range `channels` checks.
fn points_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(*POINTS.start() as i64, Some(*POINTS.end() as i64))
}

/// What a stored test's analysis depends on, hashed: the file (by its SHA-256), how it is read
/// and analysed (the test's row), the pump type (its parameters and limits) and the grid.
fn analysis_key(inputs: &TestInputs, grid: &Grid) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    // Bump when what the routes compute from an analysis changes.
    h.update(b"analysis v1\n");
    h.update(inputs.test.blob_sha256.as_bytes());
    h.update(
        format!(
            "\n{:?}\n{:?}\n{:?}\n{grid:?}",
            inputs.test, inputs.pump_type, inputs.params
        )
        .as_bytes(),
    );
    h.finalize()
        .iter()
        .take(16)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The analysis of `key`, from the state's store (`App::analyses`) or made now (on the CPU
/// pool).
async fn analysed(
    state: &AppState,
    key: &str,
    inputs: TestInputs,
    grid: Grid,
) -> Result<Arc<Analysed>, ApiError> {
    let made = state.analyses.cell(key);
    let out = state
        .on_cpu(move || {
            made.get_or_init(|| {
                inputs
                    .analyse(&grid, vec![Channel::Ps])
                    .map(|(log, analysis)| Arc::new(Analysed::new(log, analysis)))
                    .map_err(|e| e.to_string())
            })
            .clone()
        })
        .await?;
    state.analyses.settle(key, out.is_err());
    out.map_err(|e| ApiError::Internal(anyhow::anyhow!(e)))
}

/// The ETag of `what` (the route and its query) cut from the analysis `key`.
fn etag(key: &str, what: &str) -> String {
    use sha2::{Digest, Sha256};
    let h = Sha256::digest(format!("{key}\n{what}").as_bytes());
    format!(
        "\"{}\"",
        h.iter()
            .take(12)
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    )
}

/// How the browser keeps a test's views: stored, and asked again each time with the ETag (a
/// pump type's parameters or its active estimator may change what a view holds; the answer is
/// then a new ETag, else 304 without any work).
const VIEW_CACHE: &str = "private, no-cache";

/// 304 when `If-None-Match` names `etag`.
fn not_modified(headers: &header::HeaderMap, etag: &str) -> Option<Response> {
    let matches = headers
        .get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|t| {
            let t = t.trim();
            t == "*" || t.trim_start_matches("W/") == etag
        });
    matches.then(|| {
        (
            StatusCode::NOT_MODIFIED,
            [
                (header::ETAG, etag.to_owned()),
                (header::CACHE_CONTROL, VIEW_CACHE.to_owned()),
            ],
        )
            .into_response()
    })
}

/// A test's analysed log for the view `what` (its route and query), or the 304 the browser's
/// `If-None-Match` earns: the preamble of every cached view.
enum CachedView {
    /// The ETag the answer carries, and the analysis to make it from.
    Fresh(String, Arc<Analysed>),
    /// The browser's copy is still the answer.
    NotModified(Response),
}

async fn cached_view(
    state: &AppState,
    id: i64,
    headers: &header::HeaderMap,
    what: &str,
) -> Result<CachedView, ApiError> {
    let (inputs, grid) = inputs_and_grid(state, id).await?;
    let key = analysis_key(&inputs, &grid);
    let tag = etag(&key, what);
    if let Some(r) = not_modified(headers, &tag) {
        return Ok(CachedView::NotModified(r));
    }
    Ok(CachedView::Fresh(
        tag,
        analysed(state, &key, inputs, grid).await?,
    ))
}

/// `body` as JSON with its ETag.
fn with_etag<T: serde::Serialize>(etag: String, body: T) -> Response {
    (
        [
            (header::ETAG, etag),
            (header::CACHE_CONTROL, VIEW_CACHE.to_owned()),
        ],
        Json(body),
    )
        .into_response()
}

/// The test's channels, decimated on the server to min/max buckets for plotting (ask for the
/// chart's width in pixels). With `filtered` and `with_raw`, the raw channels' buckets come
/// too, in `raw`: one request for a chart that draws both. Answers carry an ETag and are
/// answered 304 when the browser sends it back and nothing they depend on changed.
#[utoipa::path(get, path = "/tests/{id}/channels", tag = "tests",
    params(("id" = i64, Path, description = "test id"), ChannelQuery),
    responses((status = 200, body = Channels),
              (status = 304, description = "Not modified: the ETag in If-None-Match is still the answer's"),
              (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn channels(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
    headers: header::HeaderMap,
    Query(q): Query<ChannelQuery>,
) -> Result<Response, ApiError> {
    let points = q.points.unwrap_or(1000);
    if !POINTS.contains(&points) {
        return Err(ApiError::validation(
            "points",
            format!("must be from {} to {}", POINTS.start(), POINTS.end()),
        ));
    }
    for (name, v) in [("from_s", q.from_s), ("to_s", q.to_s)] {
        if v.is_some_and(|v| !v.is_finite()) {
            return Err(ApiError::validation(name, "must be a finite time in s"));
        }
    }
    let (tag, a) = match cached_view(&state, id, &headers, &format!("channels {q:?}")).await? {
        CachedView::Fresh(tag, a) => (tag, a),
        CachedView::NotModified(r) => return Ok(r),
    };
    let out = state
        .on_cpu(move || -> Result<Channels, ApiError> {
            let log = &a.log;
            let fs = log.sample_rate_hz;
            let n = log.len();
            let from_s = q.from_s.unwrap_or(0.0).max(0.0);
            let to_s = q.to_s.unwrap_or(log.duration_s()).min(n as f64 / fs);
            if !(to_s > from_s) {
                return Err(ApiError::validation(
                    "to_s",
                    format!(
                        "must be after from_s ({from_s} s) and inside the log (0–{:.3} s)",
                        log.duration_s()
                    ),
                ));
            }
            let first = ((from_s * fs).floor() as usize).min(n);
            let last = ((to_s * fs).ceil() as usize).clamp(first, n);
            if q.full && last - first > 2_000_000 {
                return Err(ApiError::validation(
                    "full",
                    "the span holds more than 2 000 000 samples: narrow it",
                ));
            }
            let buckets = if q.full { last - first } else { points };
            let filtered = if q.filtered { a.filtered()? } else { None };
            let cutoff_hz = a.analysis.markers.cutoff_hz.filter(|_| filtered.is_some());
            let series = |filtered: Option<&[Vec<f64>]>| -> Vec<ChannelSeries> {
                log.channels
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let values = filtered.and_then(|f| f.get(k)).unwrap_or(&c.values);
                        ChannelSeries::new(
                            c.channel,
                            min_max_buckets(values, fs, first, last, buckets),
                        )
                    })
                    .collect()
            };
            Ok(Channels {
                sample_rate_hz: fs,
                duration_s: log.duration_s(),
                from_s,
                to_s,
                filtered: cutoff_hz.is_some(),
                cutoff_hz,
                channels: series(filtered),
                raw: (q.filtered && q.with_raw).then(|| series(None)),
            })
        })
        .await??;
    Ok(with_etag(tag, out))
}

/// Amplitude spectra of the raw and filtered signals, with the shaft, piston and cutoff markers.
#[utoipa::path(get, path = "/tests/{id}/spectra", tag = "tests",
    params(("id" = i64, Path, description = "test id")),
    responses((status = 200, body = Spectra),
              (status = 304, description = "Not modified: the ETag in If-None-Match is still the answer's"),
              (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn spectra(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
    headers: header::HeaderMap,
) -> Result<Response, ApiError> {
    let (tag, analysed) = match cached_view(&state, id, &headers, "spectra").await? {
        CachedView::Fresh(tag, a) => (tag, a),
        CachedView::NotModified(r) => return Ok(r),
    };
    let a = &analysed.analysis;
    Ok(with_etag(
        tag,
        Spectra {
            markers: a.markers,
            frequencies: a.frequencies,
            spectra: a.spectra.clone(),
        },
    ))
}

/// The steps found in the log and the windows the estimator reads.
#[utoipa::path(get, path = "/tests/{id}/steps", tag = "tests",
    params(("id" = i64, Path, description = "test id")),
    responses((status = 200, body = Steps),
              (status = 304, description = "Not modified: the ETag in If-None-Match is still the answer's"),
              (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn steps(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
    headers: header::HeaderMap,
) -> Result<Response, ApiError> {
    let (tag, analysed) = match cached_view(&state, id, &headers, "steps").await? {
        CachedView::Fresh(tag, a) => (tag, a),
        CachedView::NotModified(r) => return Ok(r),
    };
    let a = &analysed.analysis;
    Ok(with_etag(
        tag,
        Steps {
            grid_t_s: a.grid.times_s(),
            steps: a.steps.clone(),
            windows: a.windows.clone(),
        },
    ))
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct SimulatedQuery {
    /// The step's number (default: the first usable one).
    pub step: Option<usize>,
}

/// The step response of the pump as estimated, on the estimator's grid, beside the measured
/// window: for overlay.
#[utoipa::path(get, path = "/tests/{id}/simulated", tag = "tests",
    params(("id" = i64, Path, description = "test id"), SimulatedQuery),
    responses((status = 200, body = Simulated), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn simulated(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
    Query(q): Query<SimulatedQuery>,
) -> Result<Json<Simulated>, ApiError> {
    let latest = db::assessments::list_for_test(&state.db, id)
        .await?
        .into_iter()
        .next()
        .ok_or_else(|| ApiError::missing(format!("an assessment of test {id}")))?;
    let assessment: Assessment =
        serde_json::from_str(&latest.result_json).map_err(|e| ApiError::Internal(e.into()))?;
    let estimator = pipeline::estimator(&state.db, &state.estimators, latest.estimator_id).await?;
    let inputs = pipeline::test_inputs(&state.db, id).await?;
    let step = match q.step {
        Some(n) => assessment
            .steps
            .iter()
            .find(|s| s.step == n)
            .ok_or_else(|| ApiError::validation("step", format!("step {n} has no estimate")))?,
        None => assessment
            .steps
            .first()
            .ok_or_else(|| ApiError::missing("an estimated step"))?,
    };
    let (number, factor) = (step.step, step.prediction.value);
    let out = state
        .on_cpu(move || -> Result<Simulated, ApiError> {
            let (_, analysis) = inputs
                .analyse(
                    &estimator.grid(),
                    pipeline::required_channels(Some(&estimator)),
                )
                .map_err(|e| ApiError::Internal(anyhow::anyhow!(e)))?;
            let measured = analysis
                .windows
                .into_iter()
                .find(|w| w.step == number)
                .ok_or_else(|| ApiError::missing(format!("the window of step {number}")))?;
            let config = DatasetConfig {
                params: inputs.params.clone(),
                grid: estimator.grid(),
                ..DatasetConfig::default()
            };
            let factors = Factors {
                r_slope: factor.max(1e-3),
                ..Factors::default()
            };
            let row = simulate_sample(&config, &factors).map_err(ApiError::Simulation)?;
            let n = estimator.grid().len();
            Ok(Simulated {
                step: number,
                leakage_factor: factor,
                grid_t_s: estimator.grid().times_s(),
                measured,
                ps_pa: row[..n].to_vec(),
                pcp_pa: row[n..2 * n].to_vec(),
                phi_rad: row[2 * n..3 * n].to_vec(),
            })
        })
        .await??;
    Ok(Json(out))
}
