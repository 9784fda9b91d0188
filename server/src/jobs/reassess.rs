//! `reassess`: every test of a pump type assessed again with one estimator (by default the
//! type's active one), all results written in one transaction at the end. Tests whose log the
//! estimator cannot read are listed in the result, not fatal; earlier assessments are kept.

use std::collections::BTreeSet;

use crate::db::Db;
use serde_json::json;

use super::{Done, Job, JobContext, JobError, assess};
use crate::{db, error::ApiError, fleet, pipeline};

pub use pumpwatch_wire::jobs::ReassessJob;

/// The estimator `job` runs with: the one asked for, else the type's active one.
async fn estimator_of(job: &ReassessJob, db: &Db) -> Result<i64, ApiError> {
    let t = db::pump_types::find(db, job.pump_type_id)
        .await?
        .ok_or_else(|| {
            ApiError::validation("pump_type_id", format!("no pump type {}", job.pump_type_id))
        })?;
    match job.estimator_id.or(t.active_estimator_id) {
        Some(id) if db::estimators::find(db, id).await?.is_some() => Ok(id),
        Some(id) => Err(ApiError::validation(
            "estimator_id",
            format!("no estimator {id}"),
        )),
        None => Err(ApiError::validation(
            "estimator_id",
            format!("pump type {} has no active estimator", t.name),
        )),
    }
}

impl Job for ReassessJob {
    const KIND: &'static str = "reassess";

    async fn validate(&self, db: &Db) -> Result<(), ApiError> {
        estimator_of(self, db).await.map(|_| ())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let estimator_id = estimator_of(&self, &ctx.state.db)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let estimator = pipeline::estimator(&ctx.state, estimator_id)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let test_ids = db::step_tests::ids_of_type(&ctx.state.db, self.pump_type_id).await?;
        let total = test_ids.len();
        let mut results = Vec::with_capacity(total);
        let mut failed = Vec::new();
        for (i, test_id) in test_ids.iter().copied().enumerate() {
            ctx.check_cancelled()?;
            ctx.progress(
                0.95 * i as f64 / total.max(1) as f64,
                format!("assessed {i} of {total} tests"),
            );
            let inputs = match pipeline::test_inputs(&ctx.state.db, test_id).await {
                Ok(inputs) => inputs,
                Err(e) => {
                    failed.push(json!({"test_id": test_id, "error": e.to_string()}));
                    continue;
                }
            };
            let pump_id = inputs.pump.id;
            let est = estimator.clone();
            match ctx.cpu(move |_| inputs.assess(&est)).await? {
                Ok(a) => results.push((test_id, pump_id, a)),
                Err(e) => failed.push(json!({"test_id": test_id, "error": e.to_string()})),
            }
        }
        ctx.check_cancelled()?;
        ctx.progress(0.96, format!("storing {} estimates", results.len()));
        let mut tx = ctx.begin().await?;
        let mut pumps = BTreeSet::new();
        for (test_id, pump_id, a) in &results {
            assess::store(&mut tx, *test_id, estimator_id, a, Some(ctx.job_id)).await?;
            pumps.insert(*pump_id);
        }
        for pump_id in pumps {
            fleet::recompute(&mut tx, pump_id)
                .await
                .map_err(|e| JobError::Retry(format!("updating pump {pump_id}'s health: {e:#}")))?;
        }
        let message = format!(
            "{} of {total} tests assessed with estimator {estimator_id}",
            results.len()
        );
        ctx.succeed(
            tx,
            message,
            json!({"estimator_id": estimator_id, "assessed": results.len(), "failed": failed}),
        )
        .await
    }
}
