//! `calibrate_spread`: a PCA estimator's test intervals by how far its type's fleet is from the
//! model (core `trial::calibrate_spread`, `estimator::spread`), from simulated rig tests at a
//! family of spreads; stored as a new estimator, `calibrated_from` the old one. Its tests then
//! measure their prior distance, and once the type has `min_pumps` pumps with one, each test's
//! interval is read at their median.

use crate::db::Db;
use pumpwatch_core::{
    dataset::DatasetConfig,
    estimator::Method,
    trial::{self, SpreadCalibrationError, SpreadConfig},
};

use super::{Done, Job, JobContext, JobError, JobRequestError};
use crate::db;
use serde_json::json;

pub use pumpwatch_wire::jobs::CalibrateSpreadJob;

impl Job for CalibrateSpreadJob {
    const KIND: &'static str = "calibrate_spread";

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        let Some(row) = db::estimators::find(db, self.estimator_id).await? else {
            return Err(JobRequestError::invalid(
                "estimator_id",
                format!("no estimator {}", self.estimator_id),
            ));
        };
        if row.method != Method::Pca.name() {
            return Err(JobRequestError::invalid(
                "estimator_id",
                format!(
                    "estimator {} is a {} one; a spread calibration is for a PCA estimator",
                    self.estimator_id, row.method
                ),
            ));
        }
        self.check()?;
        super::check_pump_type(db, self.pump_type_id).await?;
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let (est, row, params) =
            super::calibrate::calibrating(&ctx, self.estimator_id, self.pump_type_id).await?;
        let mut config = SpreadConfig {
            family: self.family.family(),
            scales: self.scales.clone(),
            tests_per_scale: self.tests_per_scale,
            level: self.level,
            min_pumps: self.min_pumps,
            ..SpreadConfig::default()
        };
        config.trial.seed = self.seed;
        config.trial.rig.nominal = params.clone();
        let calibrated = ctx
            .cpu(move |signals| {
                let started = std::time::Instant::now();
                let pca = est
                    .pca()
                    .filter(|_| est.method() == Method::Pca)
                    .ok_or_else(|| JobError::Failed("not a PCA estimator".into()))?;
                let setup = DatasetConfig {
                    grid: pca.grid,
                    params: params.clone(),
                    ..DatasetConfig::default()
                };
                let calibration = trial::calibrate_spread(
                    pca,
                    &params,
                    &setup,
                    &config,
                    &|done, total| {
                        signals.progress(
                            0.95 * done as f64 / total.max(1) as f64,
                            format!(
                                "assessed {done} of {total} simulated rig tests in {:.1} s",
                                started.elapsed().as_secs_f64()
                            ),
                        )
                    },
                    signals.cancel_flag(),
                )
                .map_err(|e| match e {
                    SpreadCalibrationError::Cancelled => JobError::Cancelled,
                    e => JobError::Failed(e.to_string()),
                })?;
                let seconds = started.elapsed().as_secs_f64();
                (*est)
                    .clone()
                    .with_spread_calibration(calibration)
                    .map(|calibrated| (calibrated, seconds))
                    .map_err(|e| JobError::Failed(e.to_string()))
            })
            .await??;
        let (calibrated, seconds) = calibrated;
        let c = calibrated
            .spread_calibration()
            .cloned()
            .expect("just calibrated");
        let name = self
            .name
            .unwrap_or_else(|| format!("{} (fleet intervals)", row.name));
        let (lo, hi) = c.half_width_range();
        let tests = self.tests_per_scale * self.scales.len();
        let message = format!(
            "{} spreads: {:.0} % interval ± {lo:.3} … ± {hi:.3} by the fleet's median prior distance, from {} pumps; {tests} simulated rig tests in {seconds:.1} s",
            c.points.len(),
            c.level * 100.0,
            c.min_pumps
        );
        let extra = json!({ "simulated_tests": tests, "simulation_s": seconds });
        super::calibrate::store_calibrated(ctx, &row, &calibrated, &name, message, extra).await
    }
}
