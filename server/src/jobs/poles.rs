//! `poles`: pole movement with leakage and β_ps at operating points (core
//! `analysis::pole_study`), the figure of merit and the recommended test pressure; the study is
//! the job's result.

use crate::db::Db;
use pumpwatch_core::{
    analysis::{AnalysisError, pole_study, table_3_1_points},
    params::PumpParams,
    reproduction::table_3_1_params,
};

use super::{Done, Job, JobContext, JobError, JobRequestError};

pub use pumpwatch_wire::jobs::PolesJob;

impl Job for PolesJob {
    const KIND: &'static str = "poles";

    async fn validate(&self, _db: &Db) -> Result<(), JobRequestError> {
        if let Some(points) = &self.points {
            if points.is_empty() || points.len() > 20 {
                return Err(JobRequestError::invalid(
                    "points",
                    "give from 1 to 20 operating points",
                ));
            }
            for (i, p) in points.iter().enumerate() {
                if !(p.p_load_pa.is_finite() && p.p_load_pa > 0.0) {
                    return Err(JobRequestError::invalid(
                        format!("points[{i}].p_load_pa"),
                        format!("must be a positive pressure in Pa, got {}", p.p_load_pa),
                    ));
                }
            }
        }
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let points = self.points.unwrap_or_else(table_3_1_points);
        let n = points.len();
        let study = ctx
            .cpu(move |signals| {
                pole_study(
                    &table_3_1_params(&PumpParams::default()),
                    &points,
                    &|p| {
                        signals.progress(
                            0.95 * p.fraction(),
                            format!("{} of {} operating points", p.done, p.total),
                        )
                    },
                    signals.cancel_flag(),
                )
            })
            .await?
            .map_err(|e| match e {
                AnalysisError::Cancelled => JobError::Cancelled,
                other => JobError::Failed(other.to_string()),
            })?;
        let result = serde_json::to_value(&study).map_err(|e| JobError::Failed(e.to_string()))?;
        let tx = ctx.begin().await?;
        ctx.succeed(tx, format!("{n} operating points"), result)
            .await
    }
}
