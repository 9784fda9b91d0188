//! `reassess`: every test of a pump type assessed again with one estimator (by default the
//! type's active one), in parts. The job splits the type's tests into parts of about
//! `chunk_tests` tests (a pump's tests are never split), queues each as a `reassess_part` job
//! ([`super::reassess_part`]) in the same queue, and waits for them without holding a worker:
//! the parts run on any worker of any process, each storing its estimates and its pumps' health
//! in its own transaction, and the last part to end wakes this job, which then ends with the
//! combined tally. Its progress is how many parts have ended (written by each part as it ends).
//!
//! Tests whose log the estimator cannot read are listed in the result, not fatal; earlier
//! assessments are kept. A part that fails (after its attempts) fails the job and stops the
//! parts not yet run; the parts that had ended keep their estimates. Cancelling the job
//! cancels its parts.

use crate::db::Db;
use pumpwatch_wire::jobs::{DEFAULT_REASSESS_CHUNK_TESTS, MAX_REASSESS_CHUNK_TESTS};
use serde_json::{Value, json};

use super::{
    Done, Job, JobContext, JobError, JobRequestError, PartRequest, reassess_part::ReassessPartJob,
};
use crate::{db, domain::time, pipeline};

pub use pumpwatch_wire::jobs::ReassessJob;

/// The estimator `job` runs with: the one asked for, else the type's active one.
async fn estimator_of(job: &ReassessJob, db: &Db) -> Result<i64, JobRequestError> {
    let t = db::pump_types::find(db, job.pump_type_id)
        .await?
        .ok_or_else(|| {
            JobRequestError::invalid("pump_type_id", format!("no pump type {}", job.pump_type_id))
        })?;
    match job.estimator_id.or(t.active_estimator_id) {
        Some(id) if db::estimators::find(db, id).await?.is_some() => Ok(id),
        Some(id) => Err(JobRequestError::invalid(
            "estimator_id",
            format!("no estimator {id}"),
        )),
        None => Err(JobRequestError::invalid(
            "estimator_id",
            format!("pump type {} has no active estimator", t.name),
        )),
    }
}

/// The tests in parts of about `size` tests: whole pumps, in the order given, a part closed
/// before the pump that would take it past `size` (so a pump with more tests is a part alone).
pub fn split(tests: &[db::step_tests::TestOfPump], size: usize) -> Vec<Vec<i64>> {
    let size = size.max(1);
    let mut parts: Vec<Vec<i64>> = Vec::new();
    let mut current: Vec<i64> = Vec::new();
    let mut i = 0;
    while i < tests.len() {
        let pump = tests[i].pump_id;
        let end = tests[i..]
            .iter()
            .position(|t| t.pump_id != pump)
            .map_or(tests.len(), |n| i + n);
        if !current.is_empty() && current.len() + (end - i) > size {
            parts.push(std::mem::take(&mut current));
        }
        current.extend(tests[i..end].iter().map(|t| t.id));
        i = end;
    }
    if !current.is_empty() {
        parts.push(current);
    }
    parts
}

impl Job for ReassessJob {
    const KIND: &'static str = "reassess";

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        if let Some(n) = self.chunk_tests
            && !(1..=MAX_REASSESS_CHUNK_TESTS).contains(&n)
        {
            return Err(JobRequestError::invalid(
                "chunk_tests",
                format!("must be from 1 to {MAX_REASSESS_CHUNK_TESTS}"),
            ));
        }
        estimator_of(self, db).await.map(|_| ())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let parts = db::jobs::parts_of(&ctx.state.db, ctx.job_id).await?;
        if parts.is_empty() {
            queue_parts(&self, &ctx).await
        } else {
            look_at_parts(&ctx, parts).await
        }
    }
}

/// The first run: plan the parts, queue them and wait.
async fn queue_parts(job: &ReassessJob, ctx: &JobContext) -> Result<Done, JobError> {
    let estimator_id = estimator_of(job, &ctx.state.db)
        .await
        .map_err(|e| JobError::Failed(e.to_string()))?;
    // Read (and keep) the estimator now, so that one that cannot be read fails this job
    // rather than each of its parts.
    pipeline::estimator(&ctx.state.db, &ctx.state.estimators, estimator_id)
        .await
        .map_err(|e| JobError::Failed(e.to_string()))?;
    let tests = db::step_tests::of_type_by_pump(&ctx.state.db, job.pump_type_id).await?;
    let size = job.chunk_tests.unwrap_or(DEFAULT_REASSESS_CHUNK_TESTS);
    let parts = split(&tests, size);
    let mut tx = ctx.begin().await?;
    if parts.is_empty() {
        return ctx
            .succeed(
                tx,
                format!("0 of 0 tests assessed with estimator {estimator_id}"),
                json!({"estimator_id": estimator_id, "assessed": 0, "failed": [], "parts": 0}),
            )
            .await;
    }
    for test_ids in &parts {
        let part = PartRequest::ReassessPart(ReassessPartJob {
            parent_id: ctx.job_id,
            estimator_id,
            test_ids: test_ids.clone(),
        });
        super::insert_part(&mut tx, ctx.job_id, &part, ctx.created_by)
            .await
            .map_err(|e| JobError::Retry(e.to_string()))?;
    }
    let message = format!(
        "{} tests in {} parts of up to {size} tests queued; 0 of {} parts done",
        tests.len(),
        parts.len(),
        parts.len()
    );
    let done = ctx.wait_for_parts(tx, 0.02, message).await?;
    // Parts are jobs like any other: wake this process's idle workers for them.
    ctx.state.job_queued.notify_waiters();
    Ok(done)
}

/// A later run: woken by a part that ended, by a cancellation, or by the recheck.
async fn look_at_parts(ctx: &JobContext, parts: Vec<db::jobs::Part>) -> Result<Done, JobError> {
    let total = parts.len();
    let ended = parts
        .iter()
        .filter(|p| matches!(p.state.as_str(), "succeeded" | "failed" | "cancelled"))
        .count();
    if let Some(failed) = parts.iter().find(|p| p.state == "failed") {
        db::jobs::cancel_parts(&ctx.state.db, ctx.job_id, &time::now_text()).await?;
        let stored = parts.iter().filter(|p| p.state == "succeeded").count();
        return Err(JobError::Failed(format!(
            "part job {} failed: {}; {stored} of {total} parts had stored their estimates, \
                 the parts not yet run were cancelled",
            failed.id,
            failed.error.as_deref().unwrap_or("no error recorded")
        )));
    }
    if parts.iter().any(|p| p.state == "cancelled") {
        // A part was cancelled on its own (this job's own cancellation ends it before it
        // runs): the re-assessment cannot be whole, so it stops as cancelled.
        db::jobs::cancel_parts(&ctx.state.db, ctx.job_id, &time::now_text()).await?;
        return Err(JobError::Cancelled);
    }
    if ended < total {
        let tally = db::jobs::PartsTally {
            total: total as i64,
            ended: ended as i64,
            unsuccessful: 0,
        };
        let tx = ctx.begin().await?;
        return ctx
            .wait_for_parts(
                tx,
                db::jobs::parts_progress(tally),
                format!("{ended} of {total} parts done"),
            )
            .await;
    }
    // Every part succeeded: the combined tally.
    let mut assessed = 0_u64;
    let mut failed: Vec<Value> = Vec::new();
    let mut estimator_id = None;
    for part in &parts {
        let result: Value = part
            .result_json
            .as_deref()
            .and_then(|r| serde_json::from_str(r).ok())
            .ok_or_else(|| {
                JobError::Failed(format!("part job {} left no readable result", part.id))
            })?;
        assessed += result["assessed"].as_u64().unwrap_or(0);
        if let Some(list) = result["failed"].as_array() {
            failed.extend(list.iter().cloned());
        }
        estimator_id = estimator_id.or(result["estimator_id"].as_i64());
    }
    let tests = assessed as usize + failed.len();
    let message = format!(
        "{assessed} of {tests} tests assessed with estimator {} in {total} parts",
        estimator_id.map_or_else(|| "?".to_owned(), |id| id.to_string())
    );
    let tx = ctx.begin().await?;
    ctx.succeed(
        tx,
        message,
        json!({
            "estimator_id": estimator_id,
            "assessed": assessed,
            "failed": failed,
            "parts": total,
        }),
    )
    .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use db::step_tests::TestOfPump;

    fn tests(pumps: &[(i64, usize)]) -> Vec<TestOfPump> {
        let mut id = 0;
        let mut out = Vec::new();
        for &(pump_id, n) in pumps {
            for _ in 0..n {
                id += 1;
                out.push(TestOfPump { id, pump_id });
            }
        }
        out
    }

    #[test]
    fn parts_hold_whole_pumps_and_every_test_once() {
        let t = tests(&[(1, 2), (2, 2), (3, 2), (4, 5), (5, 1)]);
        let parts = split(&t, 4);
        assert_eq!(
            parts,
            vec![
                vec![1, 2, 3, 4],
                vec![5, 6],
                vec![7, 8, 9, 10, 11],
                vec![12]
            ]
        );
        let all: Vec<i64> = parts.concat();
        assert_eq!(all, (1..=12).collect::<Vec<_>>());
        assert!(split(&[], 4).is_empty());
        assert_eq!(split(&t, 0).len(), 5, "at least one pump per part");
        assert_eq!(split(&t, 100), vec![(1..=12).collect::<Vec<_>>()]);
    }
}
