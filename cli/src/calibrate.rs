//! `pumpwatch calibrate`: calibrate an estimator's test-level interval on labelled rig logs
//! (the CV interval covers simulated noise only, not model mismatch) and write it back.

use super::predict::read_estimator;
use super::rig::MISMATCHES;
use anyhow::Context;
use clap::Args;
use pumpwatch_core::estimator::LogCalibration;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::Mismatch;
use pumpwatch_core::trial::{self, TrialConfig};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The estimator to calibrate.
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Where to write the calibrated estimator.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Rig logs to calibrate on (at least ⌈level / (1 − level)⌉: 9 at 0.9).
    #[arg(long, value_name = "N", default_value_t = 40)]
    pub logs: usize,
    /// Their mismatch level: none, typical or harsh.
    #[arg(long, value_name = MISMATCHES, default_value = "typical")]
    pub mismatch: Mismatch,
    /// Seed of the first log (keep them apart from the logs you score on).
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    pub seed: u64,
    /// Nominal coverage of the interval, between 0 and 1.
    #[arg(long, value_name = "LEVEL", default_value_t = 0.9)]
    pub level: f64,
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let needed = LogCalibration::min_tests(args.level).context("--level")?;
    anyhow::ensure!(
        args.logs >= needed,
        "--logs {}: a {:.0} % interval needs at least {needed} labelled logs (split-conformal)",
        args.logs,
        args.level * 100.0
    );
    // The logs' seeds must fit: the calibration names its last one.
    args.seed
        .checked_add(args.logs as u64 - 1)
        .with_context(|| format!("--seed {} + --logs {} overflows", args.seed, args.logs))?;
    let est = read_estimator(&args.model)?;
    let config =
        TrialConfig::for_calibration(args.logs, args.seed, args.mismatch, PumpParams::default());
    let report = trial::run(
        &est,
        &PumpParams::default(),
        &config,
        &|done, total| eprint!("\rcalibrating: {done}/{total} rig logs"),
        &AtomicBool::new(false),
    );
    eprintln!();
    anyhow::ensure!(
        report.failures == 0,
        "{} of {} rig logs gave no estimate: {:?}",
        report.failures,
        args.logs,
        report
            .logs
            .iter()
            .filter_map(|l| l.error.as_deref())
            .collect::<Vec<_>>()
    );
    let cal = report.calibration(args.level, config.calibration_description())?;
    let stated = match est.stated_half_widths() {
        (narrowest, widest) if narrowest < widest => format!("± {narrowest:.4} … {widest:.4}"),
        (_, widest) => format!("± {widest:.4}"),
    };
    eprintln!(
        "on {} rig logs: RMSE {:.4}, bias {:+.4}; {:.0} % test interval ± {:.4} (uncalibrated, the {} stated {stated})",
        cal.logs,
        cal.rmse,
        cal.bias,
        cal.level * 100.0,
        cal.half_width,
        est.method().describe(),
    );
    let est = est.with_log_calibration(cal);
    std::fs::write(&args.out, est.to_json())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    Ok(())
}
