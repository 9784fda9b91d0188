//! The jobs only the server queues, as they are stored: [`PartRequest`] (a re-assessment's
//! parts and alert deliveries), their kinds and bounds, and [`insert_internal`], which puts
//! one in the `jobs` table inside the caller's transaction.
//!
//! It sits below the rooms that queue (`alerts` queues a delivery in the transaction that
//! records its event) and below `jobs`, whose modules do the work: a job's request is data,
//! its `Job` implementation is behaviour, and only the data is needed to queue it.

use serde::{Deserialize, Serialize};

use crate::db::{self, Tx};

/// What a part holds: its re-assessment, the estimator, and its tests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReassessPartJob {
    /// The `reassess` job this is a part of.
    pub parent_id: i64,
    pub estimator_id: i64,
    pub test_ids: Vec<i64>,
}

impl ReassessPartJob {
    /// Its `kind` in the table.
    pub const KIND: &'static str = "reassess_part";
    /// Attempts before it is given up.
    pub const MAX_ATTEMPTS: i64 = 3;
}

/// Send delivery `delivery_id` (a job only the server queues).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeliverJob {
    pub delivery_id: i64,
}

impl DeliverJob {
    /// Its `kind` in the table.
    pub const KIND: &'static str = "deliver";
    /// Bounded by time instead (`give_up_after`): a day of backoff is some 30 attempts by
    /// default, far more with the short backoff of tests.
    pub const MAX_ATTEMPTS: i64 = 100_000;
}

/// The kinds of job that only the server queues: a job's parts (`jobs::insert_part`) and alert
/// deliveries ([`insert_internal`]); a client cannot ask for them (they are not `JobRequest`s),
/// but sees them in the job list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PartRequest {
    /// Some tests of a re-assessment.
    ReassessPart(ReassessPartJob),
    /// One message to an alert subscription.
    Deliver(DeliverJob),
}

impl PartRequest {
    /// Its `kind` in the table and its attempts before it is given up.
    fn stored_as(&self) -> (&'static str, i64) {
        match self {
            Self::ReassessPart(_) => (ReassessPartJob::KIND, ReassessPartJob::MAX_ATTEMPTS),
            Self::Deliver(_) => (DeliverJob::KIND, DeliverJob::MAX_ATTEMPTS),
        }
    }
}

/// Queue a job only the server queues (no user's, no parent) inside the caller's transaction,
/// due at `run_after_ms` (0: at once); the caller wakes the workers after commit.
pub async fn insert_internal(
    tx: &mut Tx,
    job: &PartRequest,
    run_after_ms: i64,
) -> anyhow::Result<i64> {
    let payload =
        serde_json::to_string(job).map_err(|e| anyhow::anyhow!("serialising a job: {e}"))?;
    let (kind, max_attempts) = job.stored_as();
    Ok(db::jobs::insert_due(tx, kind, &payload, max_attempts, run_after_ms).await?)
}
