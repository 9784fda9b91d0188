//! `reassess_part`: one part of a re-assessment ([`super::reassess`]) — its tests assessed with
//! the estimator the re-assessment chose, the estimates and the health of the part's pumps
//! (whole pumps: a pump's tests are never split between parts) written in one transaction with
//! the part's end. Only a `reassess` job queues these; a client cannot ask for one.

use std::collections::BTreeSet;

use crate::db::Db;
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::{Done, Job, JobContext, JobError, assess};
use crate::{error::ApiError, fleet, pipeline};

/// What a part holds: its re-assessment, the estimator, and its tests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReassessPartJob {
    /// The `reassess` job this is a part of.
    pub parent_id: i64,
    pub estimator_id: i64,
    pub test_ids: Vec<i64>,
}

impl Job for ReassessPartJob {
    const KIND: &'static str = "reassess_part";

    async fn validate(&self, _db: &Db) -> Result<(), ApiError> {
        // Queued by its re-assessment only (`jobs::insert_part`), which has checked the estimator.
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let estimator_id = self.estimator_id;
        let estimator = pipeline::estimator(&ctx.state, estimator_id)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let total = self.test_ids.len();
        // Each type's fleet read once: the part's own estimates join it when stored.
        let mut fleets = std::collections::HashMap::new();
        let mut results = Vec::with_capacity(total);
        let mut failed = Vec::new();
        for (i, test_id) in self.test_ids.iter().copied().enumerate() {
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
            let type_id = inputs.pump.pump_type_id;
            if !fleets.contains_key(&type_id) {
                let rows =
                    pipeline::fleet_distances(&ctx.state.db, &estimator, type_id, estimator_id)
                        .await
                        .map_err(|e| JobError::Retry(format!("reading the type's fleet: {e}")))?;
                fleets.insert(type_id, std::sync::Arc::new(rows));
            }
            let fleet = fleets[&type_id].clone();
            let est = estimator.clone();
            match ctx.cpu(move |_| inputs.assess(&est, &fleet)).await? {
                Ok(a) => results.push((test_id, pump_id, a)),
                Err(e) => failed.push(json!({"test_id": test_id, "error": e.to_string()})),
            }
        }
        ctx.check_cancelled()?;
        ctx.progress(0.96, format!("storing {} estimates", results.len()));
        let mut tx = ctx.begin().await?;
        let mut pumps = BTreeSet::new();
        for (test_id, pump_id, a) in &results {
            // Recorded as made by the re-assessment (the job a client knows), not by this part.
            assess::store(&mut tx, *test_id, estimator_id, a, Some(self.parent_id)).await?;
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
            json!({
                "reassess_job_id": self.parent_id,
                "estimator_id": estimator_id,
                "assessed": results.len(),
                "failed": failed,
            }),
        )
        .await
    }
}
