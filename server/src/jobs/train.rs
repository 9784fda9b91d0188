//! `train`: an estimator from a stored training set — the PCA estimator (core
//! `estimator::train`), the model fit started from one (`ModelFitEstimator::standard`), or the
//! plateau baseline (`PlateauEstimator::calibrated`), as the job's `method` says.

use crate::db::Db;
use pumpwatch_core::{
    dataset::Dataset,
    estimator::{
        self, Artifact, EstimatorError, Method, model_fit::ModelFitEstimator,
        plateau::PlateauEstimator,
    },
};
use serde_json::json;

use super::{Done, Job, JobContext, JobError, JobRequestError};
use crate::{db, pipeline};

pub use pumpwatch_wire::jobs::TrainJob;

impl Job for TrainJob {
    const KIND: &'static str = "train";

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        if db::datasets::find(db, self.dataset_id).await?.is_none() {
            return Err(JobRequestError::invalid(
                "dataset_id",
                format!("no training set {}", self.dataset_id),
            ));
        }
        self.check()?;
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let row = db::datasets::find(&ctx.state.db, self.dataset_id)
            .await?
            .ok_or_else(|| JobError::Failed(format!("training set {} is gone", self.dataset_id)))?;
        let bytes = db::blobs::get(&ctx.state.db, &row.blob_sha256)
            .await?
            .ok_or_else(|| JobError::Failed("the training set's file is missing".into()))?;
        ctx.progress(0.02, "reading the training set");
        let (config, method) = (self.config.clone(), self.method);
        let est = ctx
            .cpu(move |signals| {
                let ds: Dataset = serde_json::from_slice(&bytes).map_err(|e| {
                    JobError::Failed(format!("the stored training set cannot be read: {e}"))
                })?;
                if method == Method::Plateau {
                    signals.progress(0.1, "fitting the flow balance's line");
                    return PlateauEstimator::calibrated(
                        &ds.config.params,
                        &ds,
                        config.interval_level,
                    )
                    .map(|p| Artifact::Plateau(p, None))
                    .map_err(|e| {
                        JobError::Failed(format!("the type's steady state cannot be found: {e}"))
                    });
                }
                // A model fit spends most of its time on the simulated steps of its interval.
                let pca_share = if method == Method::ModelFit { 0.3 } else { 0.9 };
                let pca = estimator::train(
                    &ds,
                    &config,
                    &|p| {
                        signals.progress(
                            0.05 + pca_share * p.fraction(),
                            format!("cross-validation: {} of {}", p.done, p.total),
                        )
                    },
                    signals.cancel_flag(),
                )
                .map_err(|e| match e {
                    EstimatorError::Cancelled => JobError::Cancelled,
                    other => JobError::Failed(other.to_string()),
                })?;
                if method == Method::Pca {
                    return Ok(Artifact::Pca(pca));
                }
                signals.progress(
                    0.4,
                    format!(
                        "the model fit's interval: fitting {} simulated steps",
                        estimator::model_fit::SIMULATED_INTERVAL_STEPS
                    ),
                );
                let fit = ModelFitEstimator::standard(
                    pca,
                    &ds.config,
                    config.interval_level,
                    config.seed,
                )
                .map_err(|e| JobError::Failed(format!("the model fit cannot be made: {e}")))?;
                if signals.is_cancelled() {
                    return Err(JobError::Cancelled);
                }
                Ok(Artifact::ModelFit(Box::new(fit), None))
            })
            .await??;
        ctx.progress(0.97, "storing the estimator");
        let name = self.name.unwrap_or_else(|| match (&est, est.pca()) {
            (Artifact::Pca(p), _) => format!("k = {} on training set {}", p.k, self.dataset_id),
            (_, Some(p)) => format!(
                "model fit from k = {} on training set {}",
                p.k, self.dataset_id
            ),
            _ => format!("plateau baseline on training set {}", self.dataset_id),
        });
        let mut tx = ctx.begin().await?;
        let id = pipeline::store_estimator(
            &mut tx,
            &est,
            &name,
            Some(self.dataset_id),
            None,
            ctx.created_by,
        )
        .await?;
        let message = match (&est, est.pca()) {
            (Artifact::Pca(p), _) => format!(
                "k = {}, CV RMSE {:.4}",
                p.k,
                p.cv.at(p.k).map_or(f64::NAN, |c| c.rmse)
            ),
            (_, Some(p)) => format!(
                "model fit from k = {} (CV RMSE {:.4}), test interval ±{:.4}",
                p.k,
                p.cv.at(p.k).map_or(f64::NAN, |c| c.rmse),
                est.stated_half_width()
            ),
            (_, None) => format!("plateau baseline, interval ±{:.4}", est.stated_half_width()),
        };
        ctx.succeed(tx, message, json!({ "estimator_id": id }))
            .await
    }
}
