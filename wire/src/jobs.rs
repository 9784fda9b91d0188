//! `/api/jobs`: what a client may ask the background workers to do, and a job as it runs.

use std::ops::RangeInclusive;

use pumpwatch_core::{
    analysis::{Feature, OperatingPoint},
    dataset::FactorRanges,
    estimator::{Domain, LogCalibration, Method, TrainConfig},
    grid::Signal,
    rig::{Mismatch, NamedFamily, SpreadFamily},
};
use serde::{Deserialize, Serialize};

/// A request field out of its bounds: the field (a path such as `config.folds` or `scales[2]`)
/// and what is wrong with it. The server answers it as a 422 naming the field; the dashboard's
/// forms run the same checks before they send.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    pub field: String,
    pub message: String,
}

impl FieldError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for FieldError {}

/// `value` lies in `range`, or the error names `field` and the bounds.
fn in_range(field: &str, value: usize, range: RangeInclusive<usize>) -> Result<(), FieldError> {
    if range.contains(&value) {
        Ok(())
    } else {
        Err(FieldError::new(
            field,
            format!(
                "must be from {} to {}, got {value}",
                range.start(),
                range.end()
            ),
        ))
    }
}

/// The fewest labelled logs or simulated tests that calibrate a `level` interval.
fn min_tests(level: f64) -> Result<usize, FieldError> {
    LogCalibration::min_tests(level).map_err(|e| FieldError::new("level", e.to_string()))
}

/// Any job, as a client asks for it: `{"kind": "train", …its fields}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobRequest {
    /// A Monte Carlo training set.
    Dataset(DatasetJob),
    /// Train an estimator on a training set.
    Train(TrainJob),
    /// Calibrate an estimator's test interval on labelled rig logs (a new estimator).
    Calibrate(CalibrateJob),
    /// Give a PCA estimator test intervals read at its type's fleet, from simulated rig tests
    /// at a family of spreads (a new estimator; no labelled log needed).
    CalibrateSpread(CalibrateSpreadJob),
    /// Assess one test with an estimator.
    Assess(AssessJob),
    /// Assess every test of a pump type again (after activating a new estimator).
    Reassess(ReassessJob),
    /// Relative sensitivities of the step response (Tables 2.2/2.3).
    Sensitivity(SensitivityJob),
    /// Pole movement with leakage and β_ps at operating points.
    Poles(PolesJob),
}

/// The most samples one training set may have.
pub const MAX_DATASET_SAMPLES: usize = 20_000;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DatasetJob {
    /// Shown in lists (default: "N samples, seed S").
    #[serde(default)]
    pub name: Option<String>,
    /// Simulate this type's parameter set (default: MODEL.md's).
    #[serde(default)]
    pub pump_type_id: Option<i64>,
    /// Number of samples, 20–20 000.
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// Seed of the factor draws.
    #[serde(default = "default_dataset_seed")]
    pub seed: u64,
    /// Uniform ranges of the four factors (default: Table 4.2's box).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub ranges: Option<FactorRanges>,
    /// Also draw, per sample, what real pumps and rigs vary besides leakage and the bulk moduli
    /// (the lumped constants, K_ls, the load orifices, the margin after the step) over the
    /// virtual rig's spread at this level: `typical` (what docs/assessment.md recommends for
    /// real pumps) or `harsh`. Default (or `none`): Table 4.2's set, the thesis's.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<String>))]
    pub nuisance: Option<Mismatch>,
    /// Also simulate this many samples of the nominal pump (no nuisance draws), 0–20 000, after
    /// the others: an estimator trained on the set reads a pump that is its type's model by the
    /// thesis's estimator (its nominal branch, docs/assessment.md). Only with `nuisance`.
    #[serde(default)]
    pub nominal_samples: usize,
}

impl DatasetJob {
    /// Samples of a training set a request may ask for.
    pub const SAMPLES: RangeInclusive<usize> = 20..=MAX_DATASET_SAMPLES;

    /// The checks that need no store: sample counts, and a nominal part only beside a spread.
    pub fn check(&self) -> Result<(), FieldError> {
        in_range("samples", self.samples, Self::SAMPLES)?;
        in_range(
            "nominal_samples",
            self.nominal_samples,
            0..=MAX_DATASET_SAMPLES,
        )?;
        if self.nominal_samples > 0 && matches!(self.nuisance, None | Some(Mismatch::None)) {
            return Err(FieldError::new(
                "nominal_samples",
                "needs a nuisance level (without one every sample is of the nominal pump)",
            ));
        }
        Ok(())
    }
}

fn default_samples() -> usize {
    1000
}

fn default_dataset_seed() -> u64 {
    1
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TrainJob {
    /// The training set.
    pub dataset_id: i64,
    /// Shown in lists (default: "k components on dataset N").
    #[serde(default)]
    pub name: Option<String>,
    /// How to train (signals, domain, folds, max_pcs, noise, interval level, local experts,
    /// `plateau_weight`: the plateau baseline's share in each step's estimate, in (0, 1], with
    /// ps and phi; seed); every member optional, defaults as `pumpwatch train`'s.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub config: TrainConfig,
    /// Which estimator to make: `pca` (the default: the thesis's PCA estimator, trained as
    /// `config` says), `model_fit` (a PCA estimator trained as `config` says, then the model
    /// fit started from it, with a test interval from 100 simulated steps) or `plateau` (the
    /// steady-state flow balance, its line fitted on the set; needs `ps` and `phi`).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = String, example = "pca"))]
    pub method: Method,
}

impl TrainJob {
    /// Cross-validation folds a request may ask for.
    pub const FOLDS: RangeInclusive<usize> = 2..=50;
    /// The most principal components a request may try, at most.
    pub const MAX_PCS: RangeInclusive<usize> = 1..=400;

    /// The checks that need no store: signals the method can read, folds and components.
    pub fn check(&self) -> Result<(), FieldError> {
        let signals = &self.config.signals;
        if signals.is_empty() {
            return Err(FieldError::new(
                "config.signals",
                "must name at least one signal",
            ));
        }
        if self.method == Method::Plateau
            && !(signals.contains(&Signal::Ps) && signals.contains(&Signal::Phi))
        {
            return Err(FieldError::new(
                "config.signals",
                "the plateau baseline reads the pump pressure and the swash angle: include ps and phi",
            ));
        }
        if self.method == Method::ModelFit && self.config.domain != Domain::Time {
            return Err(FieldError::new(
                "config.domain",
                "the model fit starts from a time-domain PCA estimator",
            ));
        }
        if let Some(w) = self.config.plateau_weight {
            if !(w > 0.0 && w <= 1.0) {
                return Err(FieldError::new(
                    "config.plateau_weight",
                    format!("must be in (0, 1] (got {w})"),
                ));
            }
            if !(signals.contains(&Signal::Ps) && signals.contains(&Signal::Phi)) {
                return Err(FieldError::new(
                    "config.plateau_weight",
                    "the plateau baseline blended in reads the pump pressure and the swash angle: include ps and phi",
                ));
            }
            if self.config.domain != Domain::Time {
                return Err(FieldError::new(
                    "config.plateau_weight",
                    "the plateau baseline blends into a time-domain estimator only",
                ));
            }
        }
        in_range("config.folds", self.config.folds, Self::FOLDS)?;
        in_range("config.max_pcs", self.config.max_pcs, Self::MAX_PCS)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CalibrateJob {
    /// The estimator to calibrate.
    pub estimator_id: i64,
    /// Labelled rig logs (at least ⌈level / (1 − level)⌉: 9 at 0.9), at most 500.
    #[serde(default = "default_logs")]
    pub logs: usize,
    /// How far the rig's pumps are from the nominal model.
    #[serde(default = "default_mismatch")]
    #[cfg_attr(feature = "openapi", schema(value_type = String, example = "typical"))]
    pub mismatch: Mismatch,
    /// Seed of the first log.
    #[serde(default = "default_calibration_seed")]
    pub seed: u64,
    /// Coverage of the calibrated interval, 0–1.
    #[serde(default = "default_level")]
    pub level: f64,
    /// The rig's nominal pump: this type's parameters (default: MODEL.md's).
    #[serde(default)]
    pub pump_type_id: Option<i64>,
    /// Name of the new estimator (default: the old one's, "calibrated").
    #[serde(default)]
    pub name: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CalibrateSpreadJob {
    /// The estimator (a PCA one).
    pub estimator_id: i64,
    /// The spreads simulated: `rig_levels` (the default) runs from the model through the rig's
    /// `typical` (position 1) to its `harsh` (2, the default estimator's training spread) and on;
    /// `typical` or `harsh` is that level scaled.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = String, example = "rig_levels"))]
    pub family: NamedFamily,
    /// The positions along the family, increasing (default 0.5, 1, 1.5, 2, 2.5).
    #[serde(default = "default_spread_scales")]
    pub scales: Vec<f64>,
    /// Simulated rig tests per position, 10–1000.
    #[serde(default = "default_spread_tests")]
    pub tests_per_scale: usize,
    /// Fewest pumps of a type whose tests make a fleet median, 1–10 000.
    #[serde(default = "default_min_pumps")]
    pub min_pumps: usize,
    /// Seed of the first simulated test.
    #[serde(default = "default_spread_seed")]
    pub seed: u64,
    /// Coverage of the intervals, 0–1.
    #[serde(default = "default_level")]
    pub level: f64,
    /// The simulated pumps' type: this type's parameters (default: MODEL.md's).
    #[serde(default)]
    pub pump_type_id: Option<i64>,
    /// Name of the new estimator (default: the old one's, "fleet intervals").
    #[serde(default)]
    pub name: Option<String>,
}

impl CalibrateJob {
    /// The most labelled logs a calibration may ask for.
    pub const MAX_LOGS: usize = 500;

    /// A calibration of `estimator_id` with every other field at its default.
    pub fn new(estimator_id: i64) -> Self {
        Self {
            estimator_id,
            logs: default_logs(),
            mismatch: default_mismatch(),
            seed: default_calibration_seed(),
            level: default_level(),
            pump_type_id: None,
            name: None,
        }
    }

    /// The checks that need no store: enough logs for the level, and not too many.
    pub fn check(&self) -> Result<(), FieldError> {
        let needed = min_tests(self.level)?;
        if !(needed..=Self::MAX_LOGS).contains(&self.logs) {
            return Err(FieldError::new(
                "logs",
                format!(
                    "must be from {needed} to {} for a {:.0} % interval, got {}",
                    Self::MAX_LOGS,
                    self.level * 100.0,
                    self.logs
                ),
            ));
        }
        Ok(())
    }
}

impl CalibrateSpreadJob {
    /// The most simulated tests per position.
    pub const MAX_TESTS_PER_SCALE: usize = 1000;
    /// Fewest pumps of a type that make a fleet median, as a request may set it.
    pub const MIN_PUMPS: RangeInclusive<usize> = 1..=10_000;

    /// A spread calibration of `estimator_id` with every other field at its default.
    pub fn new(estimator_id: i64) -> Self {
        Self {
            estimator_id,
            family: NamedFamily::default(),
            scales: default_spread_scales(),
            tests_per_scale: default_spread_tests(),
            min_pumps: default_min_pumps(),
            seed: default_spread_seed(),
            level: default_level(),
            pump_type_id: None,
            name: None,
        }
    }

    /// The checks that need no store: tests per position, the positions, the fleet size.
    pub fn check(&self) -> Result<(), FieldError> {
        let needed = min_tests(self.level)?.max(10);
        if !(needed..=Self::MAX_TESTS_PER_SCALE).contains(&self.tests_per_scale) {
            return Err(FieldError::new(
                "tests_per_scale",
                format!(
                    "from {needed} to {} simulated tests per scale, got {}",
                    Self::MAX_TESTS_PER_SCALE,
                    self.tests_per_scale
                ),
            ));
        }
        if !(2..=12).contains(&self.scales.len()) {
            return Err(FieldError::new(
                "scales",
                format!("from 2 to 12 scales, got {}", self.scales.len()),
            ));
        }
        let family = self.family.family();
        for (i, s) in self.scales.iter().enumerate() {
            let increasing = i == 0 || self.scales[i - 1] < *s;
            if !(s.is_finite() && *s > 0.0 && increasing) {
                return Err(FieldError::new(
                    format!("scales[{i}]"),
                    format!("{s}: the scales are positive and increasing"),
                ));
            }
            if let Err(e) = family.at(*s).validate() {
                return Err(FieldError::new(
                    format!("scales[{i}]"),
                    format!(
                        "{s}: the spread there ({}) is not one the rig can draw: {e}",
                        self.family.positions()
                    ),
                ));
            }
        }
        let pumps = self.min_pumps;
        if !Self::MIN_PUMPS.contains(&pumps) {
            return Err(FieldError::new(
                "min_pumps",
                format!("from 1 to 10 000 pumps, got {pumps}"),
            ));
        }
        Ok(())
    }
}

fn default_spread_scales() -> Vec<f64> {
    SpreadFamily::DEFAULT_POSITIONS.to_vec()
}

fn default_spread_tests() -> usize {
    200
}

fn default_min_pumps() -> usize {
    20
}

fn default_spread_seed() -> u64 {
    100_000
}

fn default_logs() -> usize {
    40
}

fn default_mismatch() -> Mismatch {
    Mismatch::Typical
}

fn default_calibration_seed() -> u64 {
    20_000
}

fn default_level() -> f64 {
    0.9
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct AssessJob {
    /// The step test.
    pub test_id: i64,
    /// The estimator (default: the active one of the pump's type).
    #[serde(default)]
    pub estimator_id: Option<i64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ReassessJob {
    pub pump_type_id: i64,
    /// Default: the type's active estimator.
    #[serde(default)]
    pub estimator_id: Option<i64>,
    /// Tests per part, 1–10 000 (default 250): the tests are assessed in parts, jobs of their
    /// own (kind `reassess_part`) that the workers of every process share; a pump's tests are
    /// never split between parts, so a part may hold more.
    #[serde(default)]
    pub chunk_tests: Option<usize>,
}

/// Tests per part of a re-assessment, unless the request says.
pub const DEFAULT_REASSESS_CHUNK_TESTS: usize = 250;
/// The most tests per part a request may ask for.
pub const MAX_REASSESS_CHUNK_TESTS: usize = 10_000;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SensitivityJob {
    /// Response features (default: ps-overshoot, ps-rise).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<String>, example = json!(["ps-overshoot", "ps-rise"])))]
    pub features: Vec<Feature>,
    /// All 19 parameters of Table 2.3 instead of Table 2.2's ten.
    #[serde(default)]
    pub all_parameters: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PolesJob {
    /// Operating points `{"name": …, "p_load_pa": …}` (default: Table 3.1's IC1–IC3).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Vec<Object>>))]
    pub points: Option<Vec<OperatingPoint>>,
}

/// A job: its state, progress, and once finished what it made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Job {
    pub id: i64,
    /// dataset, train, calibrate, assess, reassess, sensitivity or poles.
    pub kind: String,
    /// queued, running, succeeded, failed or cancelled.
    pub state: String,
    /// 0–1.
    pub progress: f64,
    pub message: String,
    pub attempts: i64,
    pub max_attempts: i64,
    pub heartbeat_at: Option<String>,
    pub cancel_requested: bool,
    pub error: Option<String>,
    pub created_by: Option<i64>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// What was asked.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub request: serde_json::Value,
    /// What it made (ids of datasets, estimators, assessments; or the analysis itself).
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub result: Option<serde_json::Value>,
    /// Links to what it made.
    pub links: Vec<String>,
}

/// The data of a `progress` event on `GET /api/jobs/{id}/events` (the `end` event carries the
/// whole [`Job`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct JobProgress {
    pub id: i64,
    pub state: String,
    /// 0–1.
    pub progress: f64,
    pub message: String,
}

impl Job {
    /// The job has ended (succeeded, failed or was cancelled): it will not change again.
    pub fn is_finished(&self) -> bool {
        matches!(self.state.as_str(), "succeeded" | "failed" | "cancelled")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_tagged_by_kind_and_fill_defaults() {
        let r: JobRequest = serde_json::from_str(r#"{"kind":"dataset","samples":40}"#).unwrap();
        assert_eq!(
            r,
            JobRequest::Dataset(DatasetJob {
                name: None,
                pump_type_id: None,
                samples: 40,
                seed: 1,
                ranges: None,
                nuisance: None,
                nominal_samples: 0,
            })
        );
        let r: JobRequest =
            serde_json::from_str(r#"{"kind":"dataset","samples":40,"nuisance":"typical"}"#)
                .unwrap();
        assert!(matches!(
            r,
            JobRequest::Dataset(DatasetJob {
                nuisance: Some(Mismatch::Typical),
                ..
            })
        ));
        let json = serde_json::to_value(JobRequest::Assess(AssessJob {
            test_id: 3,
            estimator_id: None,
        }))
        .unwrap();
        assert_eq!(json["kind"], "assess");
        assert_eq!(json["test_id"], 3);
    }

    fn train(method: Method, signals: Vec<Signal>) -> TrainJob {
        TrainJob {
            dataset_id: 1,
            name: None,
            config: TrainConfig {
                signals,
                ..TrainConfig::default()
            },
            method,
        }
    }

    #[test]
    fn a_training_request_is_checked_field_by_field() {
        assert_eq!(train(Method::Pca, Signal::ALL.to_vec()).check(), Ok(()));
        let field = |job: TrainJob| job.check().unwrap_err().field;
        assert_eq!(field(train(Method::Pca, vec![])), "config.signals");
        assert_eq!(
            field(train(Method::Plateau, vec![Signal::Ps, Signal::Pcp])),
            "config.signals"
        );
        let mut folds = train(Method::Pca, Signal::ALL.to_vec());
        folds.config.folds = 1;
        let e = folds.check().unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("config.folds", "must be from 2 to 50, got 1")
        );
        let mut pcs = train(Method::Pca, Signal::ALL.to_vec());
        pcs.config.max_pcs = 401;
        assert_eq!(field(pcs), "config.max_pcs");
    }

    #[test]
    fn calibrations_need_enough_logs_or_tests_for_their_level() {
        let mut job = CalibrateJob::new(1);
        assert_eq!(job.check(), Ok(()));
        job.logs = 8;
        assert_eq!(
            job.check().unwrap_err().to_string(),
            "logs: must be from 9 to 500 for a 90 % interval, got 8"
        );
        job.level = 1.0;
        assert_eq!(job.check().unwrap_err().field, "level");

        let mut spread = CalibrateSpreadJob::new(1);
        assert_eq!(spread.check(), Ok(()));
        spread.scales = vec![1.0, 0.5];
        assert_eq!(spread.check().unwrap_err().field, "scales[1]");
        spread.scales = vec![0.5, 1.0];
        spread.min_pumps = 0;
        assert_eq!(spread.check().unwrap_err().field, "min_pumps");
    }

    #[test]
    fn a_nominal_part_needs_a_spread_beside_it() {
        let mut job: DatasetJob = serde_json::from_str(r#"{"nominal_samples": 10}"#).unwrap();
        assert_eq!(job.check().unwrap_err().field, "nominal_samples");
        job.nuisance = Some(Mismatch::Typical);
        assert_eq!(job.check(), Ok(()));
        job.samples = 19;
        assert_eq!(job.check().unwrap_err().field, "samples");
    }

    #[test]
    fn the_defaults_are_those_a_request_without_them_gets() {
        let parsed: CalibrateSpreadJob = serde_json::from_str(r#"{"estimator_id": 4}"#).unwrap();
        assert_eq!(parsed, CalibrateSpreadJob::new(4));
        let parsed: CalibrateJob = serde_json::from_str(r#"{"estimator_id": 4}"#).unwrap();
        assert_eq!(parsed, CalibrateJob::new(4));
    }
}
