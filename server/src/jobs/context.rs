//! What a running job gets: its id, progress and cancellation, the CPU pool, and the one way to
//! end successfully.

use std::sync::{
    Arc, Mutex,
    atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering},
};

use crate::db::Tx;

use crate::{db, domain::time, state::AppState};

/// Why a job stopped without succeeding.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// Its cancellation flag was raised (by a user, by shutdown, or because the lease was lost).
    #[error("cancelled")]
    Cancelled,
    /// It cannot succeed: bad inputs, a model that cannot be solved. Not retried.
    #[error("{0}")]
    Failed(String),
    /// It might succeed later (the store was busy): retried while attempts remain.
    #[error("{0}")]
    Retry(String),
}

impl From<sqlx::Error> for JobError {
    fn from(err: sqlx::Error) -> Self {
        Self::Retry(format!("database: {err}"))
    }
}

/// Proof that a job ended through [`JobContext::succeed`], or handed its work to its parts
/// through [`JobContext::wait_for_parts`].
#[derive(Debug)]
pub struct Done(Outcome);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Succeeded,
    WaitingForParts,
}

impl Done {
    /// Whether the job is waiting for its parts (it runs again when they have ended).
    pub fn is_waiting(&self) -> bool {
        self.0 == Outcome::WaitingForParts
    }
}

/// How long a job waiting for its parts may go without a look at them when no part wakes it (a
/// part that ends wakes it when it is the last or did not succeed; this is the safety net).
pub const PARTS_RECHECK: std::time::Duration = std::time::Duration::from_secs(15);

/// Why the cancellation flag went up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StopReason {
    None = 0,
    User = 1,
    Shutdown = 2,
    LeaseLost = 3,
}

/// Progress and cancellation, shared with the heartbeat and with `core/`'s callbacks on the CPU
/// threads.
#[derive(Debug, Default)]
pub struct Signals {
    progress_bits: AtomicU64,
    message: Mutex<String>,
    pub(crate) cancel: AtomicBool,
    reason: AtomicU8,
}

impl Signals {
    /// Record progress (clamped to 0–1); cheap, callable from any thread.
    pub fn progress(&self, fraction: f64, message: impl Into<String>) {
        let fraction = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.progress_bits
            .store(fraction.to_bits(), Ordering::Relaxed);
        *self.message.lock().expect("progress lock") = message.into();
    }

    pub fn snapshot(&self) -> (f64, String) {
        (
            f64::from_bits(self.progress_bits.load(Ordering::Relaxed)),
            self.message.lock().expect("progress lock").clone(),
        )
    }

    pub fn stop(&self, reason: StopReason) {
        let _ = self.reason.compare_exchange(
            StopReason::None as u8,
            reason as u8,
            Ordering::SeqCst,
            Ordering::SeqCst,
        );
        self.cancel.store(true, Ordering::SeqCst);
    }

    pub fn reason(&self) -> StopReason {
        match self.reason.load(Ordering::SeqCst) {
            1 => StopReason::User,
            2 => StopReason::Shutdown,
            3 => StopReason::LeaseLost,
            _ => StopReason::None,
        }
    }

    /// The flag `core/` functions take.
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// A running job's handle on the world.
#[derive(Debug, Clone)]
pub struct JobContext {
    pub state: AppState,
    pub job_id: i64,
    pub created_by: Option<i64>,
    pub(crate) owner: String,
    pub signals: Arc<Signals>,
}

impl JobContext {
    pub fn progress(&self, fraction: f64, message: impl Into<String>) {
        self.signals.progress(fraction, message);
    }

    /// `Err(Cancelled)` once the flag is up: call between steps.
    pub fn check_cancelled(&self) -> Result<(), JobError> {
        if self.signals.is_cancelled() {
            Err(JobError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// Run CPU work on the blocking pool, behind the CPU semaphore; `f` gets the signals for
    /// `core/`'s progress callbacks and cancellation flag.
    pub async fn cpu<T, F>(&self, f: F) -> Result<T, JobError>
    where
        T: Send + 'static,
        F: FnOnce(&Signals) -> T + Send + 'static,
    {
        let _permit = self
            .state
            .cpu
            .acquire()
            .await
            .map_err(|_| JobError::Retry("the CPU pool is closed".into()))?;
        self.check_cancelled()?;
        let signals = self.signals.clone();
        tokio::task::spawn_blocking(move || f(&signals))
            .await
            .map_err(|e| JobError::Failed(format!("the computation panicked: {e}")))
    }

    pub async fn begin(&self) -> Result<Tx, JobError> {
        Ok(self.state.db.begin().await?)
    }

    /// Write the job's end into `tx` (which holds its results) and commit — only if this worker
    /// still holds the job and it was not cancelled meanwhile.
    pub async fn succeed(
        &self,
        mut tx: Tx,
        message: impl Into<String>,
        result: serde_json::Value,
    ) -> Result<Done, JobError> {
        self.check_cancelled()?;
        let result = result.to_string();
        let message = message.into();
        let held = db::jobs::finish(
            &mut tx,
            self.job_id,
            &self.owner,
            db::jobs::Ending {
                state: "succeeded",
                message: &message,
                error: None,
                result_json: Some(&result),
            },
            &time::now_text(),
        )
        .await?;
        if !held {
            tx.rollback().await?;
            self.signals.stop(StopReason::LeaseLost);
            return Err(JobError::Cancelled);
        }
        tx.commit().await?;
        Ok(Done(Outcome::Succeeded))
    }

    /// Hand the job's work to the parts queued in `tx` (or queued earlier) and commit: the job
    /// stays running without holding this worker, which is free for other jobs (its parts
    /// among them). The job's `run` is called again, by any worker of any process, when its
    /// parts have all ended, one did not succeed, it was cancelled, or [`PARTS_RECHECK`] has
    /// passed; it reads its parts from the store to see which.
    pub async fn wait_for_parts(
        &self,
        mut tx: Tx,
        progress: f64,
        message: impl Into<String>,
    ) -> Result<Done, JobError> {
        self.check_cancelled()?;
        let message = message.into();
        let held = db::jobs::wait_for_parts(
            &mut tx,
            self.job_id,
            &self.owner,
            progress.clamp(0.0, 1.0),
            &message,
            time::now_ms() + PARTS_RECHECK.as_millis() as i64,
            &time::now_text(),
        )
        .await?;
        if !held {
            tx.rollback().await?;
            self.signals.stop(StopReason::LeaseLost);
            return Err(JobError::Cancelled);
        }
        tx.commit().await?;
        Ok(Done(Outcome::WaitingForParts))
    }
}
