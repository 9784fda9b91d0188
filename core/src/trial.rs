//! Scoring the whole path on labelled logs of the virtual rig: rig → CSV bytes → reader →
//! filter, steps, windows → estimator → the test's estimate, against the rig's truth. Gives the
//! RMSE and interval coverage of the acceptance, and the test-level interval calibration
//! ([`LogCalibration`]) of an estimator.
//!
//! Logs run in parallel (rayon); each is fully determined by its seed.

use crate::assessment::AnalysisConfig;
#[cfg(feature = "solver")]
use crate::assessment::{ServiceLimit, analyse, assess};
#[cfg(feature = "solver")]
use crate::estimator::StepEstimator;
use crate::estimator::{CalibrationError, LogCalibration};
#[cfg(feature = "solver")]
use crate::log::{ReadOptions, read_log};
#[cfg(feature = "solver")]
use crate::params::PumpParams;
#[cfg(feature = "solver")]
use crate::rig::{self, DaqDialect, PressureUnit};
use crate::rig::{Mismatch, RigConfig};
#[cfg(feature = "solver")]
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
#[cfg(feature = "solver")]
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Which logs to score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// Number of logs.
    pub logs: usize,
    /// Their true leakage factors are spread evenly over this range (midpoints of `logs` equal
    /// cells), –.
    pub r_slope_range: (f64, f64),
    /// Seed of the first log; log `i` uses `seed + i`.
    pub seed: u64,
    /// The rig (its leakage, seed and serial are set per log).
    pub rig: RigConfig,
    /// How the logs are analysed.
    pub analysis: AnalysisConfig,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            logs: 50,
            r_slope_range: (0.01, 1.99),
            seed: 10_000,
            rig: RigConfig {
                steps: 4,
                sample_rate_hz: 5_000.0,
                mismatch: Mismatch::Typical,
                ..RigConfig::default()
            },
            analysis: AnalysisConfig::default(),
        }
    }
}

/// One scored log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialLog {
    /// Rig seed.
    pub seed: u64,
    /// True leakage factor, –.
    pub truth: f64,
    /// The test's estimate, – (None when the log gave none).
    pub estimate: Option<f64>,
    /// Its interval, –.
    pub interval: Option<(f64, f64)>,
    /// Steps used / found.
    pub steps_used: usize,
    /// Steps found.
    pub steps_found: usize,
    /// Why there is no estimate.
    pub error: Option<String>,
}

/// The scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialReport {
    /// Per log.
    pub logs: Vec<TrialLog>,
    /// RMSE of the estimates over the logs that gave one, –.
    pub rmse: f64,
    /// Mean error (estimate − truth), –.
    pub bias: f64,
    /// Fraction of those logs whose interval holds the truth.
    pub coverage: f64,
    /// Logs without an estimate.
    pub failures: usize,
}

impl TrialReport {
    /// Errors (estimate − truth) of the logs that gave an estimate.
    pub fn errors(&self) -> Vec<f64> {
        self.logs
            .iter()
            .filter_map(|l| l.estimate.map(|e| e - l.truth))
            .collect()
    }

    /// A test-level interval calibration from these logs.
    pub fn calibration(
        &self,
        level: f64,
        description: String,
    ) -> Result<LogCalibration, CalibrationError> {
        LogCalibration::from_errors(&self.errors(), level, description)
    }
}

#[cfg(feature = "solver")]
const FORMATS: [(DaqDialect, PressureUnit); 3] = [
    (DaqDialect::Comma, PressureUnit::Psi),
    (DaqDialect::SemicolonDecimalComma, PressureUnit::Bar),
    (DaqDialect::Tab, PressureUnit::Mpa),
];

/// The rig config of log `i` of a trial.
pub fn rig_config(config: &TrialConfig, i: usize) -> RigConfig {
    let (lo, hi) = config.r_slope_range;
    RigConfig {
        r_slope_factor: lo + (hi - lo) * (i as f64 + 0.5) / config.logs.max(1) as f64,
        seed: config.seed + i as u64,
        serial: format!("RIG-{}", config.seed + i as u64),
        ..config.rig.clone()
    }
}

/// Score `estimator` on the trial's logs. `progress(done, total)` after each log; `cancel`
/// stops between logs (the report then holds the logs done).
#[cfg(feature = "solver")]
pub fn run(
    estimator: &(dyn StepEstimator + Sync),
    params: &PumpParams,
    config: &TrialConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> TrialReport {
    let done = AtomicUsize::new(0);
    let logs: Vec<TrialLog> = (0..config.logs)
        .into_par_iter()
        .filter_map(|i| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let r = one(estimator, params, config, i);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, config.logs);
            Some(r)
        })
        .collect();
    let mut report = TrialReport {
        logs,
        rmse: 0.0,
        bias: 0.0,
        coverage: 0.0,
        failures: 0,
    };
    let errors = report.errors();
    let n = errors.len().max(1) as f64;
    let covered = report
        .logs
        .iter()
        .filter(|l| {
            l.interval
                .is_some_and(|(a, b)| a <= l.truth && l.truth <= b)
        })
        .count();
    report.rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    report.bias = errors.iter().sum::<f64>() / n;
    report.coverage = covered as f64 / n;
    report.failures = report.logs.len() - errors.len();
    report
}

#[cfg(feature = "solver")]
fn one(
    estimator: &dyn StepEstimator,
    params: &PumpParams,
    config: &TrialConfig,
    i: usize,
) -> TrialLog {
    let rc = rig_config(config, i);
    let mut out = TrialLog {
        seed: rc.seed,
        truth: rc.r_slope_factor,
        estimate: None,
        interval: None,
        steps_used: 0,
        steps_found: 0,
        error: None,
    };
    let result = (|| -> Result<_, String> {
        let log = rig::run(&rc).map_err(|e| e.to_string())?;
        let (dialect, unit) = FORMATS[i % FORMATS.len()];
        let csv = log.to_csv(dialect, unit);
        let read = read_log(
            &format!("{}.csv", rc.serial),
            csv.as_bytes(),
            &ReadOptions::default(),
        )
        .map_err(|e| e.to_string())?;
        let analysis = analyse(&read, params, &estimator.grid(), &config.analysis)
            .map_err(|e| e.to_string())?;
        assess(estimator, &analysis, params, &ServiceLimit::default()).map_err(|e| e.to_string())
    })();
    match result {
        Ok(a) => {
            out.estimate = Some(a.leakage_factor);
            out.interval = Some((a.lower, a.upper));
            out.steps_used = a.steps.len();
            out.steps_found = a.steps_found;
        }
        Err(e) => out.error = Some(e),
    }
    out
}
