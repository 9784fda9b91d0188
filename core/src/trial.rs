//! Scoring the whole path on labelled logs of the virtual rig: rig → CSV bytes → reader →
//! filter, steps, windows → estimator → the test's estimate, against the rig's truth. Gives the
//! RMSE and interval coverage of the acceptance, and the test-level interval calibration
//! ([`LogCalibration`]) of an estimator.
//!
//! Logs run in parallel (rayon); each is fully determined by its seed.

use crate::assessment::AnalysisConfig;
#[cfg(feature = "solver")]
use crate::assessment::LogAnalysis;
#[cfg(feature = "solver")]
use crate::assessment::{ServiceLimit, analyse, assess};
#[cfg(feature = "solver")]
use crate::dataset::DatasetConfig;
#[cfg(feature = "solver")]
use crate::estimator::StepEstimator;
use crate::estimator::{
    CalibrationError, FleetInterval, FleetSpread, LogCalibration, SpreadCalibration,
};
#[cfg(feature = "solver")]
use crate::estimator::{Estimator, SpreadPoint, conformal_half_width};
#[cfg(feature = "solver")]
use crate::log::{ReadOptions, read_log};
#[cfg(feature = "solver")]
use crate::params::PumpParams;
#[cfg(feature = "solver")]
use crate::rig::SpreadFamily;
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

impl TrialConfig {
    /// The labelled rig logs a test-level calibration is made on (`pumpwatch calibrate` and
    /// the calibrate job alike): `logs` of them from `seed`, the rig's pumps drawn at `mismatch`
    /// around `nominal`, the rest as the trials' defaults.
    pub fn for_calibration(
        logs: usize,
        seed: u64,
        mismatch: Mismatch,
        nominal: crate::params::PumpParams,
    ) -> Self {
        let defaults = Self::default();
        Self {
            logs,
            seed,
            rig: RigConfig {
                mismatch,
                nominal,
                ..defaults.rig
            },
            ..defaults
        }
    }

    /// What a calibration on these logs says it was made on: their count, mismatch, seeds and
    /// leakage range.
    pub fn calibration_description(&self) -> String {
        format!(
            "{} rig logs, mismatch {:?}, seeds {}–{}, Y_rslope {}–{}",
            self.logs,
            self.rig.mismatch,
            self.seed,
            self.seed
                .saturating_add((self.logs as u64).saturating_sub(1)),
            self.r_slope_range.0,
            self.r_slope_range.1
        )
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
    /// The test's prior distance, when measured ([`run_measuring`]), –.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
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

    /// The logs' pumps as one type's fleet: the median of their distances (each log is a pump).
    pub fn fleet(&self) -> Option<FleetSpread> {
        let d: Vec<f64> = self
            .logs
            .iter()
            .filter(|l| l.estimate.is_some())
            .filter_map(|l| l.distance)
            .collect();
        FleetSpread::of(&d)
    }

    /// The interval `calibration` gives every test of these logs as one fleet, and the fraction
    /// of the logs with an estimate whose estimate ± that half-width holds the truth; `None`
    /// when the fleet is too small or has no distances.
    pub fn fleet_coverage(&self, calibration: &SpreadCalibration) -> Option<(FleetInterval, f64)> {
        let interval = calibration.interval(&self.fleet()?)?;
        let errors = self.errors();
        let covered = errors
            .iter()
            .filter(|e| e.abs() <= interval.half_width)
            .count();
        Some((interval, covered as f64 / errors.len().max(1) as f64))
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
    run_measuring(estimator, params, config, &|_| None, progress, cancel)
}

/// [`run`], with `measure` of each log's analysis kept as its [`TrialLog::distance`].
#[cfg(feature = "solver")]
pub fn run_measuring(
    estimator: &(dyn StepEstimator + Sync),
    params: &PumpParams,
    config: &TrialConfig,
    measure: &(dyn Fn(&LogAnalysis) -> Option<f64> + Sync),
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> TrialReport {
    let make = |i: usize| -> Result<LabelledLog, String> {
        let rc = rig_config(config, i);
        let log = rig::run(&rc).map_err(|e| e.to_string())?;
        let (dialect, unit) = FORMATS[i % FORMATS.len()];
        Ok(LabelledLog {
            name: format!("{}.csv", rc.serial),
            csv: log.to_csv(dialect, unit),
        })
    };
    let label = |i: usize| {
        let rc = rig_config(config, i);
        (rc.seed, rc.r_slope_factor)
    };
    run_logs(
        estimator,
        params,
        config.logs,
        &label,
        &make,
        &config.analysis,
        measure,
        progress,
        cancel,
    )
}

/// Which logs of the second rig ([`crate::second_rig`]) to score.
#[cfg(feature = "solver")]
#[derive(Debug, Clone, PartialEq)]
pub struct SecondRigTrial {
    /// Number of logs.
    pub logs: usize,
    /// True leakage factors spread evenly over this range (midpoints of `logs` cells), –.
    pub r_slope_range: (f64, f64),
    /// Seed of the first log; log `i` uses `seed + i`.
    pub seed: u64,
    /// The bench's level.
    pub level: crate::second_rig::BenchLevel,
    /// The nuisances switched on.
    pub nuisances: crate::second_rig::Nuisances,
    /// Rising steps per log.
    pub rising_steps: usize,
    /// How the logs are analysed.
    pub analysis: AnalysisConfig,
}

#[cfg(feature = "solver")]
impl Default for SecondRigTrial {
    fn default() -> Self {
        Self {
            logs: 50,
            r_slope_range: (0.01, 1.99),
            seed: 60_000,
            level: crate::second_rig::BenchLevel::Typical,
            nuisances: crate::second_rig::Nuisances::ALL,
            rising_steps: 4,
            analysis: AnalysisConfig::default(),
        }
    }
}

#[cfg(feature = "solver")]
impl SecondRigTrial {
    /// The bench config of log `i`: leakage from the range, 5 kHz and 2 kHz in turn.
    pub fn bench_config(&self, i: usize) -> crate::second_rig::BenchConfig {
        let (lo, hi) = self.r_slope_range;
        crate::second_rig::BenchConfig {
            r_slope_factor: lo + (hi - lo) * (i as f64 + 0.5) / self.logs.max(1) as f64,
            seed: self.seed + i as u64,
            level: self.level,
            nuisances: self.nuisances,
            rising_steps: self.rising_steps,
            sample_rate_hz: if i.is_multiple_of(2) { 5000.0 } else { 2000.0 },
            ..Default::default()
        }
    }
}

/// Score `estimator` on logs of the second rig, as [`run_measuring`] does on the own rig's.
#[cfg(feature = "solver")]
pub fn run_second_rig(
    estimator: &(dyn StepEstimator + Sync),
    params: &PumpParams,
    config: &SecondRigTrial,
    measure: &(dyn Fn(&LogAnalysis) -> Option<f64> + Sync),
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> TrialReport {
    use crate::second_rig::BenchDialect;
    let make = |i: usize| -> Result<LabelledLog, String> {
        let bc = config.bench_config(i);
        let log = crate::second_rig::run(&bc).map_err(|e| e.to_string())?;
        Ok(LabelledLog {
            name: format!("BENCH-{}.csv", bc.seed),
            csv: log.to_csv(BenchDialect::ALL[i % BenchDialect::ALL.len()]),
        })
    };
    let label = |i: usize| {
        let bc = config.bench_config(i);
        (bc.seed, bc.r_slope_factor)
    };
    run_logs(
        estimator,
        params,
        config.logs,
        &label,
        &make,
        &config.analysis,
        measure,
        progress,
        cancel,
    )
}

/// A labelled log's file.
#[cfg(feature = "solver")]
struct LabelledLog {
    name: String,
    csv: String,
}

/// Score `estimator` on `n` logs: `label(i)` gives log i's seed and true factor, `make(i)` the
/// log's file.
#[cfg(feature = "solver")]
#[allow(clippy::too_many_arguments)]
fn run_logs(
    estimator: &(dyn StepEstimator + Sync),
    params: &PumpParams,
    n: usize,
    label: &(dyn Fn(usize) -> (u64, f64) + Sync),
    make: &(dyn Fn(usize) -> Result<LabelledLog, String> + Sync),
    analysis: &AnalysisConfig,
    measure: &(dyn Fn(&LogAnalysis) -> Option<f64> + Sync),
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> TrialReport {
    let done = AtomicUsize::new(0);
    let logs: Vec<TrialLog> = (0..n)
        .into_par_iter()
        .filter_map(|i| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let r = one(estimator, params, label(i), || make(i), analysis, measure);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, n);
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
    (seed, truth): (u64, f64),
    make: impl FnOnce() -> Result<LabelledLog, String>,
    analysis_config: &AnalysisConfig,
    measure: &(dyn Fn(&LogAnalysis) -> Option<f64> + Sync),
) -> TrialLog {
    let mut out = TrialLog {
        seed,
        truth,
        estimate: None,
        interval: None,
        steps_used: 0,
        steps_found: 0,
        error: None,
        distance: None,
    };
    let result = (|| -> Result<_, String> {
        let file = make()?;
        let read = read_log(&file.name, file.csv.as_bytes(), &ReadOptions::default())
            .map_err(|e| e.to_string())?;
        let analysis = analyse(&read, params, &estimator.grid(), analysis_config)
            .map_err(|e| e.to_string())?;
        let a = assess(estimator, &analysis, params, &ServiceLimit::default())
            .map_err(|e| e.to_string())?;
        Ok((a, measure(&analysis)))
    })();
    match result {
        Ok((a, distance)) => {
            out.distance = distance;
            out.estimate = Some(a.leakage_factor);
            out.interval = Some((a.lower, a.upper));
            out.steps_used = a.steps.len();
            out.steps_found = a.steps_found;
        }
        Err(e) => out.error = Some(e),
    }
    out
}

/// [`run`], each log's prior distance measured as `calibration` measures a test's
/// ([`SpreadCalibration::test_distance`]), so that the report can be scored as one type's fleet
/// ([`TrialReport::fleet_coverage`]). Fails, before any log, when the distance's fit cannot be
/// set up for `estimator`.
#[cfg(feature = "solver")]
pub fn run_in_fleet(
    estimator: &Estimator,
    calibration: &SpreadCalibration,
    params: &PumpParams,
    config: &TrialConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<TrialReport, crate::estimator::model_fit::FitError> {
    let fit = calibration.fit_for(estimator)?;
    Ok(run_measuring(
        estimator,
        params,
        config,
        &|a| calibration.test_distance(&fit, &a.windows),
        progress,
        cancel,
    ))
}

/// How [`calibrate_spread`] simulates its family of spreads.
#[cfg(feature = "solver")]
#[derive(Debug, Clone, PartialEq)]
pub struct SpreadConfig {
    /// The spreads simulated, by position: the default runs through the virtual rig's levels
    /// (`typical` at 1, `harsh` at 2, which the default estimator's training set draws,
    /// [`crate::estimator::Recipe::recommended`]), so that a fleet near the model is read among
    /// pumps that deviate the way careful rigs' do, and a far one among sloppy rigs'.
    pub family: SpreadFamily,
    /// The positions along `family`, increasing.
    pub scales: Vec<f64>,
    /// Simulated tests per scale.
    pub tests_per_scale: usize,
    /// Nominal coverage of the half-widths, 0–1.
    pub level: f64,
    /// Steps of a test fitted for its distance.
    pub steps_fitted: usize,
    /// Fewest pumps that make a fleet median.
    pub min_pumps: usize,
    /// The rig and analysis of the simulated tests; scale k's tests take the seeds from
    /// `trial.seed + k·tests_per_scale` on (`trial.logs` and `trial.rig.spread` are set per
    /// scale).
    pub trial: TrialConfig,
}

#[cfg(feature = "solver")]
impl Default for SpreadConfig {
    fn default() -> Self {
        Self {
            family: SpreadFamily::rig_levels(),
            scales: SpreadFamily::DEFAULT_POSITIONS.to_vec(),
            tests_per_scale: 200,
            level: 0.9,
            steps_fitted: 2,
            min_pumps: 20,
            trial: TrialConfig {
                seed: 100_000,
                ..TrialConfig::default()
            },
        }
    }
}

/// A spread calibration of `estimator` (trained on `setup`'s pump, test and grid): for each
/// scale of `config.base`, simulated rig tests of pumps drawn from that spread, their median
/// prior distance and the conformal half-width of their errors. `progress(done, total)` after
/// each test; `cancel` stops between tests (the result is then an error).
#[cfg(feature = "solver")]
pub fn calibrate_spread(
    estimator: &Estimator,
    params: &PumpParams,
    setup: &DatasetConfig,
    config: &SpreadConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<SpreadCalibration, SpreadCalibrationError> {
    let mut calibration = SpreadCalibration {
        level: config.level,
        points: Vec::new(),
        min_pumps: config.min_pumps,
        steps_fitted: config.steps_fitted,
        setup: DatasetConfig {
            samples: 0,
            nuisance: None,
            nominal_samples: 0,
            ..setup.clone()
        },
        fit: crate::estimator::model_fit::ModelFitConfig::default(),
        description: format!(
            "{} simulated rig tests at each of {} spreads ({} {}), seeds from {}",
            config.tests_per_scale,
            config.scales.len(),
            config
                .scales
                .iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            config.family.describe(),
            config.trial.seed
        ),
        family: Some(config.family.clone()),
    };
    // Every spread checked before any is simulated.
    for (k, &scale) in config.scales.iter().enumerate() {
        if !(scale.is_finite() && scale > 0.0 && (k == 0 || config.scales[k - 1] < scale)) {
            return Err(SpreadCalibrationError::Spread {
                scale,
                reason: "the scales must be positive and increasing".into(),
            });
        }
        config
            .family
            .at(scale)
            .validate()
            .map_err(|e| SpreadCalibrationError::Spread {
                scale,
                reason: e.to_string(),
            })?;
    }
    let total = config.scales.len() * config.tests_per_scale;
    // Per spread: its scales, the tests' absolute errors and their distances.
    let mut groups: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = Vec::new();
    for (k, &scale) in config.scales.iter().enumerate() {
        let spread = config.family.at(scale);
        let mut trial = config.trial.clone();
        trial.logs = config.tests_per_scale;
        trial.seed = config.trial.seed + (k * config.tests_per_scale) as u64;
        trial.rig.spread = Some(spread);
        let before = k * config.tests_per_scale;
        let report = run_in_fleet(
            estimator,
            &calibration,
            params,
            &trial,
            &|done, _| progress(before + done, total),
            cancel,
        )
        .map_err(|e| SpreadCalibrationError::Fit(e.to_string()))?;
        if cancel.load(Ordering::Relaxed) {
            return Err(SpreadCalibrationError::Cancelled);
        }
        let (errors, distances): (Vec<f64>, Vec<f64>) = report
            .logs
            .iter()
            .filter_map(|l| Some(((l.estimate? - l.truth).abs(), l.distance?)))
            .unzip();
        let needed = LogCalibration::min_tests(config.level)
            .map_err(|e| SpreadCalibrationError::Fit(e.to_string()))?;
        if errors.len() < needed {
            return Err(SpreadCalibrationError::TooFewTests {
                scale,
                got: errors.len(),
                needed,
            });
        }
        groups.push((vec![scale], errors, distances));
    }
    calibration.points = pooled_points(groups, config.level);
    calibration
        .validate()
        .map_err(SpreadCalibrationError::Unusable)?;
    Ok(calibration)
}

/// One point per spread — its scales, its tests' absolute errors and their distances — with
/// adjacent spreads pooled while their medians do not increase (too few tests to tell them
/// apart): each point must lie further from the model than the one before. A pooled point's
/// scale is the mean of its scales.
#[cfg(feature = "solver")]
fn pooled_points(mut groups: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>, level: f64) -> Vec<SpreadPoint> {
    let median = |d: &[f64]| FleetSpread::of(d).map_or(f64::NAN, |f| f.median_distance);
    while let Some(k) =
        (1..groups.len()).find(|&k| median(&groups[k].2) <= median(&groups[k - 1].2))
    {
        let (scales, errors, distances) = groups.remove(k);
        let previous = &mut groups[k - 1];
        previous.0.extend(scales);
        previous.1.extend(errors);
        previous.2.extend(distances);
    }
    groups
        .into_iter()
        .map(|(scales, mut errors, distances)| SpreadPoint {
            scale: scales.iter().sum::<f64>() / scales.len() as f64,
            median_distance: median(&distances),
            half_width: conformal_half_width(&mut errors, level),
            tests: distances.len(),
        })
        .collect()
}

/// A spread calibration could not be made.
#[cfg(feature = "solver")]
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SpreadCalibrationError {
    /// The fit that measures the distance could not be set up.
    #[error("the distance's model fit: {0}")]
    Fit(String),
    /// A scaled spread is not one the rig can draw.
    #[error("the spread at scale {scale}: {reason}")]
    Spread {
        /// The scale.
        scale: f64,
        /// What is wrong.
        reason: String,
    },
    /// Too few simulated tests gave an estimate and a distance.
    #[error(
        "at scale {scale} only {got} simulated tests gave an estimate and a distance; {needed} are needed"
    )]
    TooFewTests {
        /// The scale.
        scale: f64,
        /// Tests that did.
        got: usize,
        /// Tests needed.
        needed: usize,
    },
    /// The points do not make a usable calibration (the family must move away from the model).
    #[error("{0}")]
    Unusable(crate::estimator::SpreadError),
    /// Cancelled.
    #[error("cancelled")]
    Cancelled,
}

#[cfg(all(test, feature = "solver"))]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_trial_draws_the_asked_pumps_and_says_so() {
        let mut nominal = PumpParams::default();
        nominal.p_margin_pa *= 1.1;
        let config = TrialConfig::for_calibration(9, 20_000, Mismatch::Harsh, nominal.clone());
        assert_eq!((config.logs, config.seed), (9, 20_000));
        assert_eq!(config.rig.mismatch, Mismatch::Harsh);
        assert_eq!(config.rig.nominal, nominal);
        assert_eq!(config.rig.steps, TrialConfig::default().rig.steps);
        assert_eq!(
            config.calibration_description(),
            "9 rig logs, mismatch Harsh, seeds 20000–20008, Y_rslope 0.01–1.99"
        );
    }

    #[test]
    fn spreads_the_tests_cannot_tell_apart_are_pooled() {
        let group = |scale: f64, distances: &[f64]| {
            (
                vec![scale],
                vec![0.01 * scale; distances.len()],
                distances.to_vec(),
            )
        };
        let points = pooled_points(
            vec![
                group(0.25, &[1.0, 1.2, 1.4]),
                group(0.5, &[3.0, 3.5, 4.0]),
                group(1.0, &[30.0, 32.0, 34.0]),
                group(1.25, &[9.0, 11.0, 13.0]),
            ],
            0.9,
        );
        let medians: Vec<f64> = points.iter().map(|p| p.median_distance).collect();
        assert_eq!(medians, vec![1.2, 3.5, 21.5]);
        assert_eq!(points[2].scale, 1.125);
        assert_eq!(points[2].tests, 6);
        // Pooled, the errors of both spreads make its half-width: the 1.25 tests' 0.0125.
        assert_eq!(points[2].half_width, 0.0125);
    }
}
