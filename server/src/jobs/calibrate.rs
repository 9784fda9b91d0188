//! `calibrate`: an estimator's test-level interval calibrated on labelled rig logs (core
//! `trial::run`); stored as a new estimator, `calibrated_from` the old one.

use crate::db::Db;
use pumpwatch_core::{
    estimator::Artifact,
    trial::{self, TrialConfig},
};
use serde_json::json;

use super::{Done, Job, JobContext, JobError, JobRequestError};
use crate::{db, pipeline};

pub use pumpwatch_wire::jobs::CalibrateJob;

impl Job for CalibrateJob {
    const KIND: &'static str = "calibrate";

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        if db::estimators::find(db, self.estimator_id).await?.is_none() {
            return Err(JobRequestError::invalid(
                "estimator_id",
                format!("no estimator {}", self.estimator_id),
            ));
        }
        self.check()?;
        super::check_pump_type(db, self.pump_type_id).await?;
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let (est, row, params) = calibrating(&ctx, self.estimator_id, self.pump_type_id).await?;
        let config =
            TrialConfig::for_calibration(self.logs, self.seed, self.mismatch, params.clone());
        let (logs, level) = (self.logs, self.level);
        let calibrated = ctx
            .cpu(move |signals| {
                let started = std::time::Instant::now();
                let report = trial::run(
                    est.as_ref(),
                    &params,
                    &config,
                    &|done, total| {
                        signals.progress(
                            0.95 * done as f64 / total.max(1) as f64,
                            format!(
                                "assessed {done} of {total} labelled rig logs in {:.1} s",
                                started.elapsed().as_secs_f64()
                            ),
                        )
                    },
                    signals.cancel_flag(),
                );
                if signals.is_cancelled() {
                    return Err(JobError::Cancelled);
                }
                if report.failures > 0 {
                    let first = report.logs.iter().find_map(|l| l.error.clone());
                    return Err(JobError::Failed(format!(
                        "{} of {logs} rig logs gave no estimate (first: {})",
                        report.failures,
                        first.unwrap_or_default()
                    )));
                }
                let cal = report
                    .calibration(level, config.calibration_description())
                    .map_err(|e| JobError::Failed(e.to_string()))?;
                let seconds = started.elapsed().as_secs_f64();
                Ok(((*est).clone().with_log_calibration(cal), seconds))
            })
            .await??;
        let (calibrated, seconds) = calibrated;
        let cal = calibrated
            .log_calibration()
            .cloned()
            .expect("just calibrated");
        let name = self
            .name
            .unwrap_or_else(|| format!("{} (calibrated)", row.name));
        let message = format!(
            "{} logs: RMSE {:.4}, {:.0} % interval ± {:.4}; simulated and assessed in {seconds:.1} s",
            cal.logs,
            cal.rmse,
            cal.level * 100.0,
            cal.half_width
        );
        let extra = json!({ "labelled_logs": cal.logs, "simulation_s": seconds });
        store_calibrated(ctx, &row, &calibrated, &name, message, extra).await
    }
}

/// What a calibrating job starts from: the estimator, its row, and the pump it simulates (type
/// `pump_type_id`'s, else MODEL.md's).
pub(super) async fn calibrating(
    ctx: &JobContext,
    estimator_id: i64,
    pump_type_id: Option<i64>,
) -> Result<
    (
        std::sync::Arc<Artifact>,
        db::estimators::EstimatorRow,
        pumpwatch_core::params::PumpParams,
    ),
    JobError,
> {
    let est = pipeline::estimator(&ctx.state.db, &ctx.state.estimators, estimator_id)
        .await
        .map_err(|e| JobError::Failed(e.to_string()))?;
    let row = db::estimators::find(&ctx.state.db, estimator_id)
        .await?
        .ok_or_else(|| JobError::Failed(format!("estimator {estimator_id} is gone")))?;
    let params = super::simulated_params(&ctx.state.db, pump_type_id).await?;
    Ok((est, row, params))
}

/// End a calibrating job: `calibrated` stored as a new estimator `calibrated_from` `row`'s, on
/// the same training set, in the job's closing transaction; the result is `extra` (an object)
/// with the new estimator's id.
pub(super) async fn store_calibrated(
    ctx: JobContext,
    row: &db::estimators::EstimatorRow,
    calibrated: &Artifact,
    name: &str,
    message: String,
    mut extra: serde_json::Value,
) -> Result<Done, JobError> {
    let mut tx = ctx.begin().await?;
    let id = pipeline::store_estimator(
        &mut tx,
        calibrated,
        name,
        row.dataset_id,
        Some(row.id),
        ctx.created_by,
    )
    .await?;
    extra["estimator_id"] = json!(id);
    ctx.succeed(tx, message, extra).await
}
