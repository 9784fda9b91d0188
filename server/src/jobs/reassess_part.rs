//! `reassess_part`: one part of a re-assessment ([`super::reassess`]) — its tests assessed with
//! the estimator the re-assessment chose, the estimates and the health of the part's pumps
//! (whole pumps: a pump's tests are never split between parts) written in one transaction with
//! the part's end. Only a `reassess` job queues these; a client cannot ask for one.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::sync::Arc;

use crate::db::Db;
use serde_json::json;

use super::{Done, Job, JobContext, JobError, JobRequestError, assess};
use crate::{alerts, db::assessments::FleetDistanceRow, fleet, pipeline};

/// What a part holds: its re-assessment, the estimator, and its tests (the queue's type).
pub use crate::queue::ReassessPartJob;

impl Job for ReassessPartJob {
    const KIND: &'static str = ReassessPartJob::KIND;
    const MAX_ATTEMPTS: i64 = ReassessPartJob::MAX_ATTEMPTS;

    async fn validate(&self, _db: &Db) -> Result<(), JobRequestError> {
        // Queued by its re-assessment only (`jobs::insert_part`), which has checked the estimator.
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let estimator_id = self.estimator_id;
        let estimator = pipeline::estimator(&ctx.state.db, &ctx.state.estimators, estimator_id)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let total = self.test_ids.len();
        let mut failed = Vec::new();
        let mut unassessable = Vec::new();
        // With a spread calibration, every test's distance first, so that the part's tests join
        // their type's fleet before any is assessed (other parts' tests count once stored). A
        // log is read once per pass, not kept: a part may hold hundreds.
        let measuring = estimator.spread_calibration().is_some();
        let mut measured: Vec<(i64, FleetDistanceRow)> = Vec::new();
        let mut distances: HashMap<i64, Option<f64>> = HashMap::new();
        let mut types = BTreeSet::new();
        if measuring {
            for (i, test_id) in self.test_ids.iter().copied().enumerate() {
                ctx.check_cancelled()?;
                ctx.progress(
                    0.45 * i as f64 / total.max(1) as f64,
                    format!("measured {i} of {total} tests' distances from the model"),
                );
                // A test that cannot be read fails in the second pass, with its reason.
                let Ok(inputs) = pipeline::test_inputs(&ctx.state.db, test_id).await else {
                    continue;
                };
                let (pump_id, type_id) = (inputs.pump.id, inputs.pump.pump_type_id);
                let est = estimator.clone();
                if let Ok(d) = ctx.cpu(move |_| inputs.distance(&est)).await? {
                    distances.insert(test_id, d);
                    types.insert(type_id);
                    if let Some(spread_distance) = d {
                        let row = FleetDistanceRow {
                            test_id,
                            pump_id,
                            spread_distance,
                        };
                        measured.push((type_id, row));
                    }
                }
            }
        }
        let ours: HashSet<i64> = self.test_ids.iter().copied().collect();
        let mut fleets: HashMap<i64, Arc<Vec<FleetDistanceRow>>> = HashMap::new();
        for type_id in types {
            let stored =
                pipeline::fleet_distances(&ctx.state.db, &estimator, type_id, estimator_id)
                    .await
                    .map_err(|e| JobError::Retry(format!("reading the type's fleet: {e}")))?;
            let mut rows: Vec<FleetDistanceRow> = stored
                .into_iter()
                .filter(|r| !ours.contains(&r.test_id))
                .collect();
            rows.extend(
                measured
                    .iter()
                    .filter(|(t, _)| *t == type_id)
                    .map(|(_, row)| *row),
            );
            fleets.insert(type_id, Arc::new(rows));
        }
        let mut results = Vec::with_capacity(total);
        let start = if measuring { 0.45 } else { 0.0 };
        for (i, test_id) in self.test_ids.iter().copied().enumerate() {
            ctx.check_cancelled()?;
            ctx.progress(
                start + (0.95 - start) * i as f64 / total.max(1) as f64,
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
            let tested_at = inputs.test.tested_at.clone();
            let fleet = fleets
                .get(&inputs.pump.pump_type_id)
                .cloned()
                .unwrap_or_default();
            let est = estimator.clone();
            let outcome = match distances.get(&test_id) {
                Some(&distance) => {
                    ctx.cpu(move |_| inputs.assess_at(&est, &fleet, distance))
                        .await?
                }
                None => ctx.cpu(move |_| inputs.assess(&est, &fleet)).await?,
            };
            match outcome {
                Ok(a) => results.push((test_id, pump_id, a)),
                Err(e) => {
                    unassessable.push(alerts::not_assessable(
                        pump_id,
                        test_id,
                        estimator_id,
                        &tested_at,
                        &e.to_string(),
                    ));
                    failed.push(json!({"test_id": test_id, "error": e.to_string()}));
                }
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
        let mut queued = 0;
        for pump_id in pumps {
            queued += fleet::recompute(&mut tx, pump_id, &ctx.state.settings.alerts)
                .await
                .map_err(|e| JobError::Retry(format!("updating pump {pump_id}'s health: {e:#}")))?;
        }
        queued += alerts::record(&mut tx, &ctx.state.settings.alerts, &unassessable)
            .await
            .map_err(|e| JobError::Retry(format!("recording the tests not assessable: {e:#}")))?
            .jobs;
        let message = format!(
            "{} of {total} tests assessed with estimator {estimator_id}",
            results.len()
        );
        let done = ctx
            .succeed(
                tx,
                message,
                json!({
                    "reassess_job_id": self.parent_id,
                    "estimator_id": estimator_id,
                    "assessed": results.len(),
                    "failed": failed,
                }),
            )
            .await?;
        if queued > 0 {
            ctx.state.job_queued.notify_waiters();
        }
        Ok(done)
    }
}
