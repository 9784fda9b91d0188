//! `pumpwatch calibrate-spread`: give a PCA estimator test intervals that follow how far its
//! type's fleet is from the model (`estimator::spread`), from simulated rig tests at a family of
//! spreads, and write it back. No labelled log is needed; the fleet's own tests place it.

use super::predict::read_estimator;
use anyhow::Context;
use clap::Args;
use pumpwatch_core::dataset::DatasetConfig;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::NamedFamily;
use pumpwatch_core::trial::{self, SpreadConfig};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

#[derive(Debug, Args)]
pub struct CalibrateSpreadArgs {
    /// The estimator (a PCA one, from `pumpwatch train`).
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Where to write it with its spread calibration.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The spreads simulated: `rig-levels` runs from the model through the rig's `typical`
    /// (position 1) to its `harsh` (2) and on; `typical` or `harsh` is that level scaled.
    #[arg(
        long,
        value_name = "rig-levels|typical|harsh",
        default_value = "rig-levels"
    )]
    pub family: NamedFamily,
    /// The positions along the family, comma-separated and increasing.
    #[arg(
        long,
        value_name = "S,S,...",
        value_delimiter = ',',
        // `SpreadFamily::DEFAULT_POSITIONS`, written as a user types it (a test holds them equal).
        default_value = "0.5,1,1.5,2,2.5"
    )]
    pub scales: Vec<f64>,
    /// Simulated rig tests per position.
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub tests: usize,
    /// Fewest pumps of a type whose tests make a fleet median.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub min_pumps: usize,
    /// Seed of the first simulated test (keep them apart from the logs you score on).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub seed: u64,
    /// Nominal coverage of the interval, between 0 and 1.
    #[arg(long, value_name = "LEVEL", default_value_t = 0.9)]
    pub level: f64,
}

pub fn run(args: CalibrateSpreadArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.scales.windows(2).all(|w| w[0] < w[1])
            && args.scales.iter().all(|s| s.is_finite() && *s > 0.0),
        "--scales {:?}: give positive positions in increasing order",
        args.scales
    );
    anyhow::ensure!(
        args.min_pumps >= 1,
        "--min-pumps 0: a fleet has at least one pump"
    );
    let est = read_estimator(&args.model)?;
    let pca = est
        .pca()
        .filter(|_| est.method() == pumpwatch_core::estimator::Method::Pca)
        .with_context(|| {
            format!(
                "{}: a spread calibration is for a PCA estimator; this is a {} one",
                args.model.display(),
                est.method().describe()
            )
        })?
        .clone();
    let config = SpreadConfig {
        family: args.family.family(),
        scales: args.scales.clone(),
        tests_per_scale: args.tests,
        level: args.level,
        min_pumps: args.min_pumps,
        trial: trial::TrialConfig {
            seed: args.seed,
            ..SpreadConfig::default().trial
        },
        ..SpreadConfig::default()
    };
    let setup = DatasetConfig {
        grid: pca.grid,
        ..DatasetConfig::default()
    };
    let calibration = trial::calibrate_spread(
        &pca,
        &PumpParams::default(),
        &setup,
        &config,
        &|done, total| eprint!("\rcalibrating the spread: {done}/{total} simulated rig tests"),
        &AtomicBool::new(false),
    )?;
    eprintln!();
    eprintln!(
        "{:.0} % test interval by the fleet's median prior distance (–), from {} pumps on \
         ({}):",
        calibration.level * 100.0,
        calibration.min_pumps,
        args.family.positions()
    );
    for (p, label) in calibration.points.iter().zip(calibration.point_labels()) {
        eprintln!(
            "  position {:.2} ({label}): median distance {:.2}, ± {:.4} ({} tests)",
            p.scale, p.median_distance, p.half_width, p.tests
        );
    }
    let est = est.with_spread_calibration(calibration)?;
    std::fs::write(&args.out, est.to_json())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use pumpwatch_core::rig::SpreadFamily;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: CalibrateSpreadArgs,
    }

    #[test]
    fn the_default_spreads_are_the_cores() {
        let cli = Cli::try_parse_from(["calibrate-spread", "--model", "m.json", "--out", "o.json"])
            .unwrap();
        assert_eq!(cli.args.family, NamedFamily::RigLevels);
        assert_eq!(cli.args.scales, SpreadFamily::DEFAULT_POSITIONS);
    }
}
