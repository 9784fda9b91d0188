//! `/api/jobs`: create (training set, train, calibrate, assess, re-assess, sensitivity, poles),
//! list, read, cancel; progress by polling or as Server-Sent Events.

use std::{convert::Infallible, time::Duration};

use axum::{
    Json,
    extract::State,
    http::StatusCode,
    response::sse::{Event, KeepAlive, Sse},
};
use futures_util::stream::{self, Stream};
use serde::Deserialize;

use crate::{
    auth::{Authorized, Engineering, View},
    db::{self, jobs::JobRow},
    domain::time,
    error::{ApiError, Problem},
    jobs::{self, JobRequest},
    routes::extract::{JsonObject, Path, Query},
    state::AppState,
};

pub use pumpwatch_wire::jobs::{Job, JobProgress};

/// A refused or unqueueable job request as the API answers it: an invalid field is a 422 naming
/// it, a row the request reaches through another a 404, a full queue a 429 (retry in 10 s), the
/// store's failure or a request that would not serialise a logged 500.
///
/// It lives here, in the HTTP layer, rather than in `error`: `jobs` is in the state's cycle of
/// rooms, and `error` importing it would pull `error` into that cycle.
impl From<jobs::JobRequestError> for ApiError {
    fn from(e: jobs::JobRequestError) -> Self {
        use jobs::JobRequestError as E;
        match e {
            E::Invalid { field, message } => Self::Validation { field, message },
            E::Missing { what } => Self::Missing { what },
            E::QueueFull { .. } => Self::TooMany {
                message: e.to_string(),
                retry_after_s: Some(10),
            },
            E::Database(err) => Self::Database(err),
            e @ E::Serialise { .. } => Self::Internal(anyhow::anyhow!("{e}")),
        }
    }
}

pub fn view(row: JobRow) -> Job {
    let request = serde_json::from_str(&row.payload_json).unwrap_or_default();
    let result: Option<serde_json::Value> = row
        .result_json
        .as_deref()
        .and_then(|r| serde_json::from_str(r).ok());
    let mut links = Vec::new();
    if let Some(r) = &result {
        for (key, path) in [
            ("dataset_id", "/api/datasets"),
            ("estimator_id", "/api/estimators/"),
            ("test_id", "/api/tests/"),
        ] {
            if let Some(id) = r.get(key).and_then(|v| v.as_i64()) {
                links.push(if path.ends_with('/') {
                    format!("{path}{id}")
                } else {
                    path.to_owned()
                });
            }
        }
    }
    Job {
        id: row.id,
        kind: row.kind,
        state: row.state,
        progress: row.progress,
        message: row.message,
        attempts: row.attempts,
        max_attempts: row.max_attempts,
        heartbeat_at: row.heartbeat_at,
        cancel_requested: row.cancel_requested,
        error: row.error,
        created_by: row.created_by,
        created_at: row.created_at,
        started_at: row.started_at,
        finished_at: row.finished_at,
        request,
        result,
        links,
    }
}

/// Queue a job. 429 when you already have the most unfinished jobs one user may have.
#[utoipa::path(post, path = "/jobs", tag = "jobs", request_body = JobRequest,
    responses((status = 202, body = Job), (status = 429, body = Problem), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    who: Authorized<Engineering>,
    JsonObject(request): JsonObject<JobRequest>,
) -> Result<(StatusCode, Json<Job>), ApiError> {
    let id = jobs::enqueue(&state, &request, Some(who.user_id())).await?;
    let row = db::jobs::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("job"))?;
    Ok((StatusCode::ACCEPTED, Json(view(row))))
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct JobQuery {
    /// queued, running, succeeded, failed, cancelled.
    #[param(schema_with = state_schema)]
    pub state: Option<String>,
    /// dataset, train, calibrate, calibrate_spread, assess, reassess, reassess_part,
    /// sensitivity, poles, deliver.
    #[param(schema_with = kind_schema)]
    pub kind: Option<String>,
    /// At most this many (default 50, at most 500).
    #[param(schema_with = limit_schema)]
    pub limit: Option<i64>,
    /// Jobs older than this id (paging).
    pub before_id: Option<i64>,
}

const STATES: [&str; 5] = ["queued", "running", "succeeded", "failed", "cancelled"];
/// The most jobs one list answers.
const MAX_LIMIT: i64 = 500;

// The query's schemas in the OpenAPI document, from the lists `list` checks.
fn state_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::one_of(&STATES)
}
fn kind_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::one_of(&jobs::KINDS)
}
fn limit_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(1, Some(MAX_LIMIT))
}

/// Jobs, newest first.
#[utoipa::path(get, path = "/jobs", tag = "jobs", params(JobQuery),
    responses((status = 200, body = Vec<Job>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
    Query(q): Query<JobQuery>,
) -> Result<Json<Vec<Job>>, ApiError> {
    if let Some(s) = &q.state
        && !STATES.contains(&s.as_str())
    {
        return Err(ApiError::validation(
            "state",
            format!("must be one of {}", STATES.join(", ")),
        ));
    }
    if let Some(k) = &q.kind
        && !jobs::KINDS.contains(&k.as_str())
    {
        return Err(ApiError::validation(
            "kind",
            format!("must be one of {}", jobs::KINDS.join(", ")),
        ));
    }
    let limit = q.limit.unwrap_or(50);
    if !(1..=MAX_LIMIT).contains(&limit) {
        return Err(ApiError::validation(
            "limit",
            format!("must be from 1 to {MAX_LIMIT}"),
        ));
    }
    let rows = db::jobs::list(
        &state.db,
        q.state.as_deref(),
        q.kind.as_deref(),
        limit,
        q.before_id,
    )
    .await?;
    Ok(Json(rows.into_iter().map(view).collect()))
}

#[utoipa::path(get, path = "/jobs/{id}", tag = "jobs",
    params(("id" = i64, Path, description = "job id")),
    responses((status = 200, body = Job), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<Job>, ApiError> {
    let row = db::jobs::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("job {id}")))?;
    Ok(Json(view(row)))
}

/// Cancel: a queued job ends at once, a running one stops within a second and writes nothing.
#[utoipa::path(post, path = "/jobs/{id}/cancel", tag = "jobs",
    params(("id" = i64, Path, description = "job id")),
    responses((status = 202, body = Job), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn cancel(
    State(state): State<AppState>,
    _: Authorized<Engineering>,
    Path(id): Path<i64>,
) -> Result<(StatusCode, Json<Job>), ApiError> {
    let row = db::jobs::request_cancel(&state.db, id, &time::now_text())
        .await?
        .ok_or_else(|| ApiError::missing(format!("job {id}")))?;
    // A message whose queued job ended here will not be sent: its delivery log says so now.
    if row.kind == "deliver" && row.state == "cancelled" {
        db::deliveries::settle_ended_jobs(&state.db, &time::now_text()).await?;
    }
    Ok((StatusCode::ACCEPTED, Json(view(row))))
}

/// How often the event stream looks at the job.
const EVENT_POLL: Duration = Duration::from_millis(200);

/// The job's progress as Server-Sent Events: a `progress` event whenever progress, message or
/// state change, and a final `end` event (the whole job) when it has finished. Read from the
/// store, so any process can answer, whichever runs the job.
#[utoipa::path(get, path = "/jobs/{id}/events", tag = "jobs",
    params(("id" = i64, Path, description = "job id")),
    responses((status = 200, content_type = "text/event-stream", body = String,
               description = "`event: progress` with {state, progress, message}; `event: end` with the job"),
              (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn events(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    if db::jobs::find(&state.db, id).await?.is_none() {
        return Err(ApiError::missing(format!("job {id}")));
    }
    #[derive(Clone, PartialEq)]
    struct Seen(String, f64, String);
    let stream = stream::unfold(
        (state, None::<Seen>, false),
        move |(state, last, ended)| async move {
            if ended {
                return None;
            }
            let mut first = last.is_none();
            loop {
                if !first {
                    tokio::time::sleep(EVENT_POLL).await;
                }
                first = false;
                let row = match db::jobs::find(&state.db, id).await {
                    Ok(Some(row)) => row,
                    Ok(None) | Err(_) => {
                        let e = Event::default().event("error").data("the job is gone");
                        return Some((Ok(e), (state, last, true)));
                    }
                };
                let seen = Seen(row.state.clone(), row.progress, row.message.clone());
                if row.is_finished() && last.as_ref() == Some(&seen) {
                    let body = serde_json::to_string(&view(row)).unwrap_or_default();
                    let e = Event::default().event("end").data(body);
                    return Some((Ok(e), (state, last, true)));
                }
                // A finished job's last progress goes out first, then `end` at the next turn.
                if last.as_ref() != Some(&seen) {
                    let data = JobProgress {
                        id,
                        state: row.state.clone(),
                        progress: row.progress,
                        message: row.message.clone(),
                    };
                    let body = serde_json::to_string(&data).unwrap_or_default();
                    let e = Event::default().event("progress").data(body);
                    return Some((Ok(e), (state, Some(seen), false)));
                }
            }
        },
    );
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}
