//! `train`: an estimator from a stored training set (core `estimator::train`).

use crate::db::Db;
use pumpwatch_core::{
    dataset::Dataset,
    estimator::{self, EstimatorError},
};
use serde_json::json;

use super::{Done, Job, JobContext, JobError};
use crate::{db, error::ApiError, routes::estimators::store_estimator};

pub use pumpwatch_wire::jobs::TrainJob;

impl Job for TrainJob {
    const KIND: &'static str = "train";

    async fn validate(&self, db: &Db) -> Result<(), ApiError> {
        if db::datasets::find(db, self.dataset_id).await?.is_none() {
            return Err(ApiError::validation(
                "dataset_id",
                format!("no training set {}", self.dataset_id),
            ));
        }
        if self.config.signals.is_empty() {
            return Err(ApiError::validation(
                "config.signals",
                "must name at least one signal",
            ));
        }
        if !(2..=50).contains(&self.config.folds) {
            return Err(ApiError::validation(
                "config.folds",
                format!("must be from 2 to 50, got {}", self.config.folds),
            ));
        }
        if !(1..=400).contains(&self.config.max_pcs) {
            return Err(ApiError::validation(
                "config.max_pcs",
                format!("must be from 1 to 400, got {}", self.config.max_pcs),
            ));
        }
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
        let config = self.config.clone();
        let est = ctx
            .cpu(move |signals| {
                let ds: Dataset = serde_json::from_slice(&bytes).map_err(|e| {
                    JobError::Failed(format!("the stored training set cannot be read: {e}"))
                })?;
                estimator::train(
                    &ds,
                    &config,
                    &|p| {
                        signals.progress(
                            0.05 + 0.9 * p.fraction(),
                            format!("cross-validation: {} of {}", p.done, p.total),
                        )
                    },
                    signals.cancel_flag(),
                )
                .map_err(|e| match e {
                    EstimatorError::Cancelled => JobError::Cancelled,
                    other => JobError::Failed(other.to_string()),
                })
            })
            .await??;
        ctx.progress(0.97, "storing the estimator");
        let name = self
            .name
            .unwrap_or_else(|| format!("k = {} on training set {}", est.k, self.dataset_id));
        let mut tx = ctx.begin().await?;
        let id = store_estimator(
            &mut tx,
            &est,
            &name,
            Some(self.dataset_id),
            None,
            ctx.created_by,
        )
        .await?;
        let message = format!(
            "k = {}, CV RMSE {:.4}",
            est.k,
            est.cv.at(est.k).map_or(f64::NAN, |p| p.rmse)
        );
        ctx.succeed(tx, message, json!({ "estimator_id": id }))
            .await
    }
}
