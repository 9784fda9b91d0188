//! The workers: claim a job, run it with a heartbeat that renews its lease and carries its
//! progress to the table, and end it as it ended.

use std::{
    sync::{Arc, atomic::Ordering},
    time::Duration,
};

use tokio::task::JoinSet;

use super::{
    StoredJob,
    context::{JobContext, JobError, Signals, StopReason},
};
use crate::{
    db::{self, jobs::Claimed},
    domain::time,
    state::AppState,
};

/// How often a running job's progress is written and its lease renewed.
pub const HEARTBEAT: Duration = Duration::from_millis(250);
/// Runs a job may lose to the death of its process before it is given up (a job that crashes
/// its process would otherwise take every restart down with it).
pub const MAX_INTERRUPTIONS: i64 = 25;
/// How often an idle worker looks for work queued by another process.
const POLL: Duration = Duration::from_millis(500);

/// Start `n` workers; they stop claiming when `state.shutting_down` is raised and end when their
/// current job has stopped.
pub fn spawn_workers(state: &AppState, n: usize) -> JoinSet<()> {
    let mut set = JoinSet::new();
    for _ in 0..n {
        set.spawn(worker(state.clone()));
    }
    set
}

async fn worker(state: AppState) {
    loop {
        if state.shutting_down.load(Ordering::SeqCst) {
            return;
        }
        let notified = state.job_queued.notified();
        tokio::pin!(notified);
        notified.as_mut().enable();
        match claim(&state).await {
            Ok(Some(job)) => run_claimed(&state, job).await,
            Ok(None) => {
                tokio::select! {
                    () = &mut notified => {}
                    () = tokio::time::sleep(POLL) => {}
                }
            }
            Err(err) => {
                tracing::warn!(error = %err, "claiming a job failed; retrying");
                tokio::time::sleep(POLL).await;
            }
        }
    }
}

async fn claim(state: &AppState) -> Result<Option<Claimed>, sqlx::Error> {
    db::jobs::claim(
        &state.db,
        &state.worker_id,
        time::now_ms(),
        state.settings.job_lease.as_millis() as i64,
        &time::now_text(),
    )
    .await
}

/// Run one claimed job to its end (also when it panics).
pub async fn run_claimed(state: &AppState, job: Claimed) {
    let id = job.id;
    if job.cancel_requested {
        end(state, id, "cancelled", "cancelled", None).await;
        return;
    }
    if job.interruptions > MAX_INTERRUPTIONS {
        let error = format!(
            "gave up after {} interrupted runs: the process died each time (out of memory?)",
            job.interruptions
        );
        end(state, id, "failed", "failed", Some(&error)).await;
        return;
    }
    let request = match StoredJob::from_stored(&job.kind, &job.payload_json) {
        Ok(r) => r,
        Err(e) => {
            let error = format!(
                "the stored request of this {} job cannot be read: {e}",
                job.kind
            );
            end(state, id, "failed", "failed", Some(&error)).await;
            return;
        }
    };
    let backoff_ms = request.backoff_ms(job.attempts, &state.settings);
    tracing::info!(job = id, kind = %job.kind, attempt = job.attempts, "job started");
    let signals = Arc::new(Signals::default());
    signals.progress(0.0, "started");
    let ctx = JobContext {
        state: state.clone(),
        job_id: id,
        created_by: job.created_by,
        owner: state.worker_id.clone(),
        signals: signals.clone(),
    };
    let heartbeat = tokio::spawn(heartbeat(state.clone(), id, signals.clone()));
    let outcome = tokio::spawn(request.run(ctx)).await;
    heartbeat.abort();
    let outcome = match outcome {
        Ok(outcome) => outcome,
        Err(panic) => Err(JobError::Failed(format!("the job panicked: {panic}"))),
    };
    match outcome {
        Ok(done) if done.is_waiting() => {
            tracing::info!(job = id, "job waiting for its parts; this worker is free");
        }
        Ok(_done) => tracing::info!(job = id, "job succeeded"),
        Err(JobError::Cancelled) => match signals.reason() {
            StopReason::Shutdown => {
                let _ = db::jobs::requeue(
                    &state.db,
                    id,
                    &state.worker_id,
                    "parked at shutdown; it starts again when a worker is free",
                    None,
                    0,
                    true,
                )
                .await;
                tracing::info!(job = id, "job parked as queued at shutdown");
            }
            StopReason::LeaseLost => {
                tracing::warn!(job = id, "job's lease was lost: another worker has it");
            }
            StopReason::User | StopReason::None => {
                end(state, id, "cancelled", "cancelled", None).await;
                tracing::info!(job = id, "job cancelled");
            }
        },
        Err(JobError::Retry(error)) if job.attempts < job.max_attempts => {
            let _ = db::jobs::requeue(
                &state.db,
                id,
                &state.worker_id,
                &format!("attempt {} failed; retrying", job.attempts),
                Some(&error),
                time::now_ms() + backoff_ms,
                false,
            )
            .await;
            tracing::warn!(job = id, %error, "job failed; retrying");
        }
        Err(JobError::Retry(error) | JobError::Failed(error)) => {
            end(state, id, "failed", "failed", Some(&error)).await;
            tracing::warn!(job = id, %error, "job failed");
        }
    }
}

/// End a job this worker holds, with no results.
async fn end(state: &AppState, id: i64, job_state: &str, message: &str, error: Option<&str>) {
    let result = async {
        let mut tx = state.db.begin().await?;
        db::jobs::finish(
            &mut tx,
            id,
            &state.worker_id,
            db::jobs::Ending {
                state: job_state,
                message,
                error,
                result_json: None,
            },
            &time::now_text(),
        )
        .await?;
        tx.commit().await
    }
    .await;
    if let Err(err) = result {
        tracing::error!(job = id, error = %err, "could not record the job's end");
    }
}

/// Every [`HEARTBEAT`]: write progress, renew the lease, and raise the flag on cancellation,
/// shutdown, or a lost lease.
async fn heartbeat(state: AppState, id: i64, signals: Arc<Signals>) {
    let mut tick = tokio::time::interval(HEARTBEAT);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        if state.shutting_down.load(Ordering::SeqCst) {
            signals.stop(StopReason::Shutdown);
        }
        let (progress, message) = signals.snapshot();
        let lease_expires_ms = time::now_ms() + state.settings.job_lease.as_millis() as i64;
        match db::jobs::heartbeat(
            &state.db,
            id,
            &state.worker_id,
            progress,
            &message,
            lease_expires_ms,
            &time::now_text(),
        )
        .await
        {
            Ok(Some(true)) => signals.stop(StopReason::User),
            Ok(Some(false)) => {}
            Ok(None) => signals.stop(StopReason::LeaseLost),
            Err(err) => tracing::warn!(job = id, error = %err, "heartbeat failed"),
        }
    }
}
