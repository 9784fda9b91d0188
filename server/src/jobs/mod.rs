//! Background jobs: one module per kind behind the [`Job`] trait, over the `jobs` table.
//!
//! A request ([`JobRequest`], tagged by `kind`) is checked and queued by [`enqueue`]; workers
//! ([`runner`]) claim jobs from the table, run them with a [`JobContext`] (progress, cancellation,
//! the CPU pool) and end them. A job writes its results and its end in one transaction
//! ([`JobContext::succeed`]), so a cancelled, failed or interrupted job leaves nothing half-written.

pub mod assess;
pub mod calibrate;
pub mod calibrate_spread;
pub mod context;
pub mod dataset;
pub mod deliver;
pub mod poles;
pub mod reassess;
pub mod reassess_part;
pub mod runner;
pub mod sensitivity;
pub mod train;

use std::future::Future;

use crate::db::Db;
use serde::{Serialize, de::DeserializeOwned};

pub use context::{Done, JobContext, JobError};

use crate::{
    db,
    state::{AppState, Settings},
};

pub use pumpwatch_wire::jobs::JobRequest;

/// Why a job request was refused, or could not be queued, before any worker saw it.
///
/// The jobs know nothing of HTTP: the HTTP layer answers each variant with its status and
/// problem+json body (the conversion sits in `routes::jobs`). The messages are written for the
/// client; they are also what a job that re-checks its request while it runs fails with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JobRequestError {
    /// A value out of range or inconsistent, or an id that names no stored row: `field` is the
    /// request's member at fault (a JSON path such as `points[2].p_load_pa`).
    #[error("invalid `{field}`: {message}")]
    Invalid { field: String, message: String },

    /// A row the request reaches through another one is gone: `what` names it (`pump 12`).
    #[error("{what} not found")]
    Missing { what: String },

    /// The user has `open` unfinished jobs, the most one user may have queued
    /// ([`Settings::max_jobs_per_user`]).
    #[error(
        "you have {open} unfinished jobs, the most one user may have queued: wait for some to \
         finish"
    )]
    QueueFull { open: i64 },

    /// The store failed.
    #[error(transparent)]
    Database(#[from] sqlx::Error),

    /// The request could not be serialised for the queue (our bug): `what` says which
    /// (`a job request`).
    #[error("serialising {what}: {source}")]
    Serialise {
        what: &'static str,
        source: serde_json::Error,
    },
}

impl JobRequestError {
    /// An invalid `field` (a JSON path), with what is wrong with it.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A row the request depends on is missing (`pump 12`).
    pub fn missing(what: impl Into<String>) -> Self {
        Self::Missing { what: what.into() }
    }
}

/// A request's own `check()` (in `pumpwatch_wire::jobs`) names the field at fault.
impl From<pumpwatch_wire::jobs::FieldError> for JobRequestError {
    fn from(e: pumpwatch_wire::jobs::FieldError) -> Self {
        Self::invalid(e.field, e.message)
    }
}

/// One kind of job.
pub trait Job: Serialize + DeserializeOwned + Send + Sync + 'static {
    /// The `kind` in the table and in requests.
    const KIND: &'static str;
    /// Attempts before a job that keeps failing (or keeps being interrupted) is given up.
    const MAX_ATTEMPTS: i64 = 3;

    /// The wait before the next attempt after `attempts` attempts, the last of which failed in
    /// a way that may pass (`JobError::Retry`), ms: 2, 4, 8 … 64 s by default.
    fn backoff_ms(attempts: i64, _settings: &Settings) -> i64 {
        1000 * (1_i64 << attempts.clamp(0, 6))
    }

    /// Check the request against the store before it is queued (ids exist, values in range):
    /// a bad request is refused (a 4xx at the API), not a failed job.
    fn validate(&self, db: &Db) -> impl Future<Output = Result<(), JobRequestError>> + Send;

    /// Do the work; end by [`JobContext::succeed`], which writes the results.
    fn run(self, ctx: JobContext) -> impl Future<Output = Result<Done, JobError>> + Send;
}

macro_rules! each_kind {
    ($request:expr, $job:ident => $body:expr) => {
        match $request {
            JobRequest::Dataset($job) => $body,
            JobRequest::Train($job) => $body,
            JobRequest::Calibrate($job) => $body,
            JobRequest::CalibrateSpread($job) => $body,
            JobRequest::Assess($job) => $body,
            JobRequest::Reassess($job) => $body,
            JobRequest::Sensitivity($job) => $body,
            JobRequest::Poles($job) => $body,
        }
    };
}

/// A request's optional `pump_type_id` names a stored type (the field named when not).
async fn check_pump_type(db: &Db, id: Option<i64>) -> Result<(), JobRequestError> {
    if let Some(id) = id
        && db::pump_types::find(db, id).await?.is_none()
    {
        return Err(JobRequestError::invalid(
            "pump_type_id",
            format!("no pump type {id}"),
        ));
    }
    Ok(())
}

/// The pump a job simulates: type `id`'s parameter set, else MODEL.md's.
async fn simulated_params(
    db: &Db,
    id: Option<i64>,
) -> Result<pumpwatch_core::params::PumpParams, JobError> {
    let Some(id) = id else {
        return Ok(pumpwatch_core::params::PumpParams::default());
    };
    let t = db::pump_types::find(db, id)
        .await?
        .ok_or_else(|| JobError::Failed(format!("pump type {id} is gone")))?;
    crate::pipeline::type_params(&t).map_err(|e| JobError::Failed(e.to_string()))
}

fn kind_of<J: Job>(_: &J) -> &'static str {
    J::KIND
}

fn max_attempts_of<J: Job>(_: &J) -> i64 {
    J::MAX_ATTEMPTS
}

fn backoff_ms_of<J: Job>(_: &J, attempts: i64, settings: &Settings) -> i64 {
    J::backoff_ms(attempts, settings)
}

/// What the server does with a [`JobRequest`] (the type is the API's, `pumpwatch_wire::jobs`).
pub(crate) trait Dispatch {
    fn kind(&self) -> &'static str;
    fn max_attempts(&self) -> i64;
    fn backoff_ms(&self, attempts: i64, settings: &Settings) -> i64;
    async fn validate(&self, db: &Db) -> Result<(), JobRequestError>;
    async fn run(self, ctx: JobContext) -> Result<Done, JobError>;
}

/// Every kind's name, for errors and the job list's filter (the parts' kinds included).
pub const KINDS: [&str; 10] = [
    dataset::DatasetJob::KIND,
    train::TrainJob::KIND,
    calibrate::CalibrateJob::KIND,
    calibrate_spread::CalibrateSpreadJob::KIND,
    assess::AssessJob::KIND,
    reassess::ReassessJob::KIND,
    reassess_part::ReassessPartJob::KIND,
    sensitivity::SensitivityJob::KIND,
    poles::PolesJob::KIND,
    deliver::DeliverJob::KIND,
];

impl Dispatch for JobRequest {
    fn kind(&self) -> &'static str {
        each_kind!(self, job => kind_of(job))
    }

    fn max_attempts(&self) -> i64 {
        each_kind!(self, job => max_attempts_of(job))
    }

    fn backoff_ms(&self, attempts: i64, settings: &Settings) -> i64 {
        each_kind!(self, job => backoff_ms_of(job, attempts, settings))
    }

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        each_kind!(self, job => job.validate(db).await)
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        each_kind!(self, job => job.run(ctx).await)
    }
}

pub use crate::queue::PartRequest;

macro_rules! each_part {
    ($request:expr, $job:ident => $body:expr) => {
        match $request {
            PartRequest::ReassessPart($job) => $body,
            PartRequest::Deliver($job) => $body,
        }
    };
}

impl Dispatch for PartRequest {
    fn kind(&self) -> &'static str {
        each_part!(self, job => kind_of(job))
    }

    fn max_attempts(&self) -> i64 {
        each_part!(self, job => max_attempts_of(job))
    }

    fn backoff_ms(&self, attempts: i64, settings: &Settings) -> i64 {
        each_part!(self, job => backoff_ms_of(job, attempts, settings))
    }

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        each_part!(self, job => job.validate(db).await)
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        each_part!(self, job => job.run(ctx).await)
    }
}

/// A job as stored: a client's request, or a part a job queued.
#[derive(Debug, Clone)]
pub(crate) enum StoredJob {
    Request(JobRequest),
    Part(PartRequest),
}

impl StoredJob {
    /// Read a stored job of `kind` from its payload.
    pub(crate) fn from_stored(kind: &str, payload_json: &str) -> serde_json::Result<Self> {
        if kind == reassess_part::ReassessPartJob::KIND || kind == deliver::DeliverJob::KIND {
            serde_json::from_str(payload_json).map(Self::Part)
        } else {
            serde_json::from_str(payload_json).map(Self::Request)
        }
    }

    pub(crate) async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        match self {
            Self::Request(request) => request.run(ctx).await,
            Self::Part(part) => part.run(ctx).await,
        }
    }

    /// The wait before its next attempt after `attempts` ([`Job::backoff_ms`]).
    pub(crate) fn backoff_ms(&self, attempts: i64, settings: &Settings) -> i64 {
        match self {
            Self::Request(request) => request.backoff_ms(attempts, settings),
            Self::Part(part) => part.backoff_ms(attempts, settings),
        }
    }
}

/// Queue a part of job `parent_id` inside its transaction (see [`JobContext::wait_for_parts`]);
/// it belongs to the parent's user, but counts against no queue bound.
pub async fn insert_part(
    tx: &mut crate::db::Tx,
    parent_id: i64,
    part: &PartRequest,
    created_by: Option<i64>,
) -> Result<i64, JobRequestError> {
    let payload = serde_json::to_string(part).map_err(|source| JobRequestError::Serialise {
        what: "a job part",
        source,
    })?;
    Ok(db::jobs::insert_part(
        tx,
        parent_id,
        part.kind(),
        &payload,
        part.max_attempts(),
        created_by,
    )
    .await?)
}

/// Check `request`, bound the user's queue, and queue it; wakes an idle worker.
pub async fn enqueue(
    state: &AppState,
    request: &JobRequest,
    created_by: Option<i64>,
) -> Result<i64, JobRequestError> {
    request.validate(&state.db).await?;
    let mut tx = state.db.begin().await?;
    if let Some(user) = created_by {
        let open = db::jobs::open_for_user(&mut tx, user).await?;
        if open >= state.settings.max_jobs_per_user {
            return Err(JobRequestError::QueueFull { open });
        }
    }
    let id = insert(&mut tx, request, created_by).await?;
    tx.commit().await?;
    state.job_queued.notify_waiters();
    Ok(id)
}

/// Queue inside the caller's transaction (an upload and its assessment job commit together);
/// the caller wakes the workers after commit (`state.job_queued.notify_waiters()`).
pub async fn insert(
    tx: &mut crate::db::Tx,
    request: &JobRequest,
    created_by: Option<i64>,
) -> Result<i64, JobRequestError> {
    let payload = serde_json::to_string(request).map_err(|source| JobRequestError::Serialise {
        what: "a job request",
        source,
    })?;
    Ok(db::jobs::insert(
        &mut *tx,
        request.kind(),
        &payload,
        request.max_attempts(),
        created_by,
    )
    .await?)
}
