//! `assess`: one test's leakage estimate (core `assessment::assess`) with its pump type's
//! parameters and an estimator (by default the type's active one); the pump's health follows.

use crate::db::{Db, Tx};
use pumpwatch_core::assessment::Assessment;
use serde_json::json;
use std::collections::BTreeSet;

use super::{Done, Job, JobContext, JobError, JobRequest, JobRequestError};
use crate::{alerts, db, fleet, pipeline};
use pumpwatch_wire::jobs::ReassessJob;

pub use pumpwatch_wire::jobs::AssessJob;

/// The estimator a test is assessed with: the one asked for, else its type's active one.
pub async fn resolve_estimator(
    db: &Db,
    test_id: i64,
    asked: Option<i64>,
) -> Result<i64, JobRequestError> {
    let test = db::step_tests::find(db, test_id)
        .await?
        .ok_or_else(|| JobRequestError::invalid("test_id", format!("no test {test_id}")))?;
    if let Some(id) = asked {
        return match db::estimators::find(db, id).await? {
            Some(_) => Ok(id),
            None => Err(JobRequestError::invalid(
                "estimator_id",
                format!("no estimator {id}"),
            )),
        };
    }
    let pump = db::pumps::find(db, test.pump_id)
        .await?
        .ok_or_else(|| JobRequestError::missing(format!("pump {}", test.pump_id)))?;
    let t = db::pump_types::find(db, pump.pump_type_id)
        .await?
        .ok_or_else(|| JobRequestError::missing(format!("pump type {}", pump.pump_type_id)))?;
    t.active_estimator_id.ok_or_else(|| {
        JobRequestError::invalid(
            "estimator_id",
            format!(
                "pump type {} has no active estimator: train one and activate it, or name one",
                t.name
            ),
        )
    })
}

impl Job for AssessJob {
    const KIND: &'static str = "assess";

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        resolve_estimator(db, self.test_id, self.estimator_id)
            .await
            .map(|_| ())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let estimator_id = resolve_estimator(&ctx.state.db, self.test_id, self.estimator_id)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let estimator = pipeline::estimator(&ctx.state.db, &ctx.state.estimators, estimator_id)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let inputs = pipeline::test_inputs(&ctx.state.db, self.test_id)
            .await
            .map_err(|e| JobError::Failed(e.to_string()))?;
        let fleet = pipeline::fleet_distances(
            &ctx.state.db,
            &estimator,
            inputs.pump.pump_type_id,
            estimator_id,
        )
        .await
        .map_err(|e| JobError::Retry(format!("reading the type's fleet: {e}")))?;
        ctx.progress(0.1, "reading and filtering the log");
        let (pump_id, type_id) = (inputs.pump.id, inputs.pump.pump_type_id);
        let active = inputs.pump_type.active_estimator_id == Some(estimator_id);
        let pumps_before: BTreeSet<i64> = fleet
            .iter()
            .filter(|r| r.test_id != self.test_id)
            .map(|r| r.pump_id)
            .collect();
        let min_pumps = estimator.spread_calibration().map(|c| c.min_pumps);
        let tested_at = inputs.test.tested_at.clone();
        let assessment = match ctx.cpu(move |_| inputs.assess(&estimator, &fleet)).await? {
            Ok(a) => a,
            Err(e) => {
                // The test cannot be assessed: an event (once per test and estimator, however
                // often this job runs), then the job fails with the reason.
                let error = e.to_string();
                let event =
                    alerts::not_assessable(pump_id, self.test_id, estimator_id, &tested_at, &error);
                let mut tx = ctx.begin().await?;
                let recorded = alerts::record(&mut tx, &ctx.state.settings.alerts, &[event])
                    .await
                    .map_err(|e| JobError::Retry(format!("recording the event: {e:#}")))?;
                tx.commit().await?;
                if recorded.jobs > 0 {
                    ctx.state.job_queued.notify_waiters();
                }
                return Err(JobError::Failed(error));
            }
        };
        // The test that brings the type's fleet to `min_pumps` re-assesses the type with its
        // active estimator, so that the tests before it are read at the fleet too (queued
        // before this job's transaction opens: SQLite has one writer).
        let mut reassessing = None;
        if let Some(min) = min_pumps
            && active
            && assessment.spread_distance.is_some()
            && pumps_before.len() < min
            && pumps_before.len() + usize::from(!pumps_before.contains(&pump_id)) >= min
        {
            let request = JobRequest::Reassess(ReassessJob {
                pump_type_id: type_id,
                estimator_id: Some(estimator_id),
                chunk_tests: None,
            });
            match super::enqueue(&ctx.state, &request, None).await {
                Ok(id) => reassessing = Some(id),
                Err(e) => tracing::warn!(
                    type_id,
                    error = %e,
                    "the fleet reached its size, but its re-assessment could not be queued"
                ),
            }
        }
        ctx.progress(0.9, "storing the estimate");
        let mut tx = ctx.begin().await?;
        let id = store(
            &mut tx,
            self.test_id,
            estimator_id,
            &assessment,
            Some(ctx.job_id),
        )
        .await?;
        let queued = fleet::recompute(&mut tx, pump_id, &ctx.state.settings.alerts)
            .await
            .map_err(|e| JobError::Retry(format!("updating the pump's health: {e:#}")))?;
        let mut message = format!(
            "Y_rslope {:.3} [{:.3}, {:.3}] from {} of {} steps",
            assessment.leakage_factor,
            assessment.lower,
            assessment.upper,
            assessment.steps.len(),
            assessment.steps_found
        );
        if let Some(job) = reassessing {
            message.push_str(&format!(
                "; the type's fleet now sets the intervals: its tests are re-assessed (job {job})"
            ));
        }
        let done = ctx
            .succeed(
                tx,
                message,
                json!({ "assessment_id": id, "test_id": self.test_id, "reassess_job_id": reassessing }),
            )
            .await?;
        if queued > 0 {
            ctx.state.job_queued.notify_waiters();
        }
        Ok(done)
    }
}

/// Store one assessment; the pump's health is not recomputed here.
pub async fn store(
    tx: &mut Tx,
    test_id: i64,
    estimator_id: i64,
    a: &Assessment,
    job_id: Option<i64>,
) -> Result<i64, JobError> {
    let result_json =
        serde_json::to_string(a).map_err(|e| JobError::Failed(format!("serialising: {e}")))?;
    // The columns are what the pump's class and trend rest on: the leakage at the type's
    // reference oil temperature when it could be normalised, else as measured. `result_json`
    // keeps both.
    let (leakage_factor, leakage_lower, leakage_upper, r_slope_m3_s_pa, case_drain_ref_m3_s) =
        match &a.normalised {
            Some(n) => (
                n.leakage_factor,
                n.lower,
                n.upper,
                n.r_slope_m3_s_pa,
                n.case_drain_at_reference_m3_s,
            ),
            None => (
                a.leakage_factor,
                a.lower,
                a.upper,
                a.r_slope_m3_s_pa,
                a.case_drain_at_reference_m3_s,
            ),
        };
    Ok(db::assessments::insert(
        &mut *tx,
        &db::assessments::NewAssessment {
            test_id,
            estimator_id,
            leakage_factor,
            leakage_lower,
            leakage_upper,
            r_slope_m3_s_pa,
            case_drain_ref_m3_s,
            result_json: &result_json,
            job_id,
            spread_distance: a.spread_distance,
        },
    )
    .await?)
}
