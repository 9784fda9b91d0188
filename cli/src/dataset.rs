//! `pumpwatch dataset`: generate a Monte Carlo training set with a progress bar.

use super::{dataset_file, flags};
use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use pumpwatch_core::dataset::{DatasetConfig, DatasetError, FactorRanges, generate};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// Number of samples.
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub samples: usize,
    /// Seed of the factor draws.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Factor ranges as JSON (`{"r_slope": {"min": 0.01, "max": 1.99}, …}`; default Table 4.2).
    #[arg(long, value_name = "FILE")]
    pub ranges: Option<PathBuf>,
    /// Also draw what a real pump of the type varies besides leakage and bulk moduli (the
    /// lumped constants, the flow setting, the load orifices, the margin after the step), with
    /// the spread of the virtual rig's level of that name (`docs/assessment.md`).
    #[arg(long, value_name = "typical|harsh")]
    pub nuisance: Option<pumpwatch_core::rig::Mismatch>,
    /// With `--nuisance`: also simulate N samples of the nominal pump (no nuisance draws) after
    /// the others, for the trained estimator's nominal branch (3000 recommended with the swash
    /// angle, docs/assessment.md).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub nominal_samples: usize,
    /// Output file: .json (native, read by `train`), .npz (NumPy, read by `train`) or .csv.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    let ranges = match &args.ranges {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            serde_json::from_str::<FactorRanges>(&text)
                .with_context(|| format!("{}: factor ranges", path.display()))?
        }
        None => FactorRanges::default(),
    };
    let config = DatasetConfig {
        samples: args.samples,
        seed: args.seed,
        ranges,
        nuisance: args
            .nuisance
            .map(pumpwatch_core::dataset::NuisanceRanges::of),
        nominal_samples: args.nominal_samples,
        ..Default::default()
    };
    let bar = ProgressBar::new(config.total_samples() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {elapsed} (eta {eta})")
            .expect("static template"),
    );
    let started = std::time::Instant::now();
    let generated = generate(
        &config,
        &|p| bar.set_position(p.done as u64),
        &AtomicBool::new(false),
    );
    bar.finish_and_clear();
    let ds = generated.map_err(|err| match &err {
        DatasetError::InvalidConfig { field, reason } => {
            if let Some(flag_err) = flags::core_field(
                &[
                    ("samples", "--samples"),
                    ("nominal_samples", "--nominal-samples"),
                ],
                field,
                reason,
            ) {
                flag_err
            } else if let (Some(path), true) = (&args.ranges, field.starts_with("ranges.")) {
                // The range came from the file: say which.
                anyhow::anyhow!("{}: {err}", path.display())
            } else {
                err.into()
            }
        }
        _ => err.into(),
    })?;
    dataset_file::write(&args.out, &ds)?;
    eprintln!(
        "{} samples in {:.2} s → {} ({} failed)",
        ds.len(),
        started.elapsed().as_secs_f64(),
        args.out.display(),
        ds.failures.len()
    );
    for f in &ds.failures {
        eprintln!(
            "  sample {} failed at factors {:?}: {}",
            f.index, f.factors, f.error
        );
    }
    Ok(())
}
