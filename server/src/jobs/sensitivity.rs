//! `sensitivity`: relative sensitivities of the step response to the parameters (core
//! `analysis::sensitivity_table`, Tables 2.2/2.3); the table is the job's result.

use crate::db::Db;
use pumpwatch_core::analysis::{
    AnalysisError, Feature, Parameter, SensitivitySetup, sensitivity_table,
};

use super::{Done, Job, JobContext, JobError, JobRequestError};

pub use pumpwatch_wire::jobs::SensitivityJob;

impl Job for SensitivityJob {
    const KIND: &'static str = "sensitivity";

    async fn validate(&self, _db: &Db) -> Result<(), JobRequestError> {
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let features = if self.features.is_empty() {
            vec![Feature::PsOvershoot, Feature::PsRise]
        } else {
            self.features
        };
        let parameters: &'static [Parameter] = if self.all_parameters {
            &Parameter::TABLE_2_3
        } else {
            Parameter::TABLE_2_2
        };
        let table = ctx
            .cpu(move |signals| {
                let setup = SensitivitySetup::table_2_1()?;
                sensitivity_table(
                    &setup,
                    parameters,
                    &features,
                    &|p| {
                        signals.progress(
                            0.95 * p.fraction(),
                            format!("{} of {} parameters", p.done, p.total),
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
        let result = serde_json::to_value(&table).map_err(|e| JobError::Failed(e.to_string()))?;
        let tx = ctx.begin().await?;
        ctx.succeed(tx, format!("{} parameters", parameters.len()), result)
            .await
    }
}
