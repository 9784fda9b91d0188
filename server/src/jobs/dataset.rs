//! `dataset`: a Monte Carlo training set (core `dataset::generate`), stored as JSON in a blob.

use crate::db::Db;
use pumpwatch_core::{
    dataset::{self, DatasetConfig, DatasetError, NuisanceRanges},
    rig::Mismatch,
};
use serde_json::json;

use super::{Done, Job, JobContext, JobError, JobRequestError};
use crate::{auth::secret, db};

pub use pumpwatch_wire::jobs::DatasetJob;

impl Job for DatasetJob {
    const KIND: &'static str = "dataset";

    async fn validate(&self, db: &Db) -> Result<(), JobRequestError> {
        self.check()?;
        super::check_pump_type(db, self.pump_type_id).await?;
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let params = super::simulated_params(&ctx.state.db, self.pump_type_id).await?;
        let config = DatasetConfig {
            samples: self.samples,
            seed: self.seed,
            ranges: self.ranges.unwrap_or_default(),
            params,
            nuisance: match self.nuisance {
                None | Some(Mismatch::None) => None,
                Some(level) => Some(NuisanceRanges::of(level)),
            },
            nominal_samples: self.nominal_samples,
            ..DatasetConfig::default()
        };
        let config_json =
            serde_json::to_string(&config).map_err(|e| JobError::Failed(e.to_string()))?;
        let (ds, bytes, seconds) = ctx
            .cpu(move |signals| {
                let started = std::time::Instant::now();
                let ds = dataset::generate(
                    &config,
                    &|p| {
                        signals.progress(
                            0.95 * p.fraction(),
                            format!(
                                "simulated {} of {} samples in {:.1} s",
                                p.done,
                                p.total,
                                started.elapsed().as_secs_f64()
                            ),
                        )
                    },
                    signals.cancel_flag(),
                )?;
                let seconds = started.elapsed().as_secs_f64();
                let bytes = serde_json::to_vec(&ds).expect("a dataset serialises");
                Ok::<_, DatasetError>((ds, bytes, seconds))
            })
            .await?
            .map_err(|e| match e {
                DatasetError::Cancelled { .. } => JobError::Cancelled,
                other => JobError::Failed(other.to_string()),
            })?;
        ctx.progress(0.97, "storing the training set");
        let sha = secret::sha256_hex(&bytes);
        let name = self
            .name
            .unwrap_or_else(|| format!("{} samples, seed {}", self.samples, self.seed));
        let mut tx = ctx.begin().await?;
        db::blobs::put(&mut tx, &sha, &bytes).await?;
        let id = db::datasets::insert(
            &mut tx,
            &db::datasets::NewDataset {
                name: &name,
                blob_sha256: &sha,
                samples: ds.len() as i64,
                failures: ds.failures.len() as i64,
                config_json: &config_json,
                created_by: ctx.created_by,
            },
        )
        .await?;
        let message = format!(
            "{} samples ({} failed to simulate) in {seconds:.2} s",
            ds.len(),
            ds.failures.len()
        );
        // The time spent simulating, s (the store's part is the job's own timestamps').
        let result = json!({
            "dataset_id": id,
            "samples": ds.len(),
            "failures": ds.failures.len(),
            "simulation_s": seconds,
        });
        ctx.succeed(tx, message, result).await
    }
}
