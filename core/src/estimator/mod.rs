//! The leakage estimator (thesis Ch. 4): z-scored signals, PCA, components ranked by their
//! correlation with the target factor, least squares on the top k, K-fold cross-validation over
//! k, noise augmentation, and a split-conformal prediction interval.
//!
//! Because principal-component scores are uncorrelated and centred on the training data, the
//! least-squares fit on any subset of them decouples: each weight is `tᵀy / tᵀt`. One PCA per
//! fold therefore gives the fit for every k at once.
//!
//! The trained [`Estimator`] is a value: everything prediction needs (grid, signals,
//! normalisation, the used part of the basis, weights, interval) plus the training config and CV
//! metrics, serialised as JSON with a SHA-256 content hash.
//!
//! Beside the thesis's estimator: local experts ([`local`]), the same estimator trained again on
//! the samples near each of a few leakage levels and blended by the global estimate, which
//! follows the curvature that one linear map over the whole factor box cannot; the plateau
//! baseline ([`plateau`]); the model-based fit ([`model_fit`]), Levenberg–Marquardt on the
//! pump model started from a PCA estimate; and the nominal branch ([`nominal`]), the thesis's
//! estimator inside a nuisance-trained one for the steps the type's model explains to within
//! the noise. All read a step's windows through [`StepEstimator`].
//! [`recipe`] says which of them to train, and how, for real pumps; [`Artifact`] is any of
//! them as stored, saying which it holds ([`Method`]).
//!
//! The folder is laid out by method, as linfa lays out its algorithms; everything a caller
//! needs is re-exported here:
//! - this file: the errors, [`Prediction`], [`IntervalBasis`], [`StepWindow`] and the
//!   [`StepEstimator`] trait every method answers through;
//! - [`pca`]: the thesis's estimator — `config` (signals, domain, target, ranking, noise, the
//!   training config), `design` (a sample on the grid, its feature row, the design matrix),
//!   `training` (cross-validation, the fit, the conformal half-width, scoring), `model` (the
//!   trained [`Estimator`]: JSON, checks, prediction);
//! - [`local`], [`nominal`], [`plateau`]: the local experts, the nominal branch and the plateau
//!   baseline (with its blend);
//! - [`model_fit`]: the model-based fit, its `config` built without the solver too;
//! - [`calibration`]: the test intervals beyond cross-validation — on labelled logs (`logs`) and
//!   at the fleet (`spread`);
//! - [`artifact`]: which method a stored artifact holds ([`Method`]) and [`Artifact`], any of
//!   them as stored;
//! - [`recipe`]: what to train for real pumps.

pub mod artifact;
pub mod calibration;
pub mod local;
pub mod model_fit;
pub mod nominal;
pub mod pca;
pub mod plateau;
pub mod recipe;

#[cfg(feature = "solver")]
pub use artifact::Artifact;
pub use artifact::Method;
pub use calibration::{
    CalibrationError, FleetInterval, FleetSpread, LogCalibration, SpreadCalibration, SpreadError,
    SpreadPoint,
};
pub use local::{LocalConfig, LocalExpert};
pub use nominal::NominalBranch;
pub use pca::{
    CvPoint, CvReport, Domain, Estimator, FORMAT_VERSION, GridSample, NoiseConfig, PerSignal,
    Ranking, Target, TrainConfig, conformal_half_width, design_matrix, evaluate, features, train,
};
pub use recipe::Recipe;

use crate::grid::{Grid, Signal};
use crate::params::R_SLOPE_MEDIAN_M3_S_PA;
use crate::pca::PcaError;
use serde::{Deserialize, Serialize};

/// Training or loading failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EstimatorError {
    /// Too few samples for the folds.
    #[error("training needs at least {needed} samples for {folds}-fold CV (got {got})")]
    TooFewSamples {
        needed: usize,
        got: usize,
        folds: usize,
    },
    /// A config field is unusable.
    #[error("train config field `{field}` {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    /// PCA failed.
    #[error(transparent)]
    Pca(#[from] PcaError),
    /// The cancellation flag was raised.
    #[error("training cancelled")]
    Cancelled,
    /// The training set is damaged (shape, NaN).
    #[error("unusable training set: {0}")]
    Dataset(#[from] crate::dataset::DatasetError),
}

/// A sample does not fit the estimator, or an artifact is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PredictError {
    /// Different grid.
    #[error("sample grid {got:?} differs from the estimator's {expected:?}")]
    GridMismatch { expected: Grid, got: Grid },
    /// A signal the estimator needs is missing.
    #[error("sample lacks signal `{}` which the estimator uses", .0.name())]
    MissingSignal(Signal),
    /// Wrong number of points.
    #[error("signal `{}` has {got} points, the estimator's grid has {expected}", .signal.name())]
    LengthMismatch {
        signal: Signal,
        expected: usize,
        got: usize,
    },
    /// NaN or infinity.
    #[error("signal `{}` is not finite at point {index}", .signal.name())]
    NonFinite { signal: Signal, index: usize },
    /// A feature row of the wrong length.
    #[error("a feature row of {got} values, the estimator takes {expected}")]
    FeatureCount { expected: usize, got: usize },
}

/// Loading a serialised estimator failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ArtifactError {
    /// Not JSON of the expected shape.
    #[error("not a PumpWatch estimator: {0}")]
    Malformed(String),
    /// Written by an incompatible version.
    #[error("estimator format version {got} is not supported (this build reads {expected})")]
    Version { expected: u32, got: u32 },
    /// The content does not match its hash: corrupted or edited.
    #[error(
        "estimator content hash mismatch (stored {stored}, computed {computed}): the file is corrupted or was edited"
    )]
    HashMismatch { stored: String, computed: String },
    /// A field is out of range or does not fit the others (sizes, scales, levels).
    #[error("estimator field `{field}` {reason}")]
    Inconsistent { field: &'static str, reason: String },
}

/// One estimate with its interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// The target factor (for leakage: Y_rslope, dimensionless).
    pub value: f64,
    /// Lower end of the prediction interval.
    pub lower: f64,
    /// Upper end.
    pub upper: f64,
    /// Nominal coverage of the interval.
    pub level: f64,
    /// Read by the thesis's estimator because the step is the pump type's model to within the
    /// noise ([`NominalBranch`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub nominal_model: bool,
}

impl Prediction {
    /// For a leakage estimator: R_slope, m³/(s·Pa).
    pub fn r_slope_m3_s_pa(&self) -> f64 {
        self.value * R_SLOPE_MEDIAN_M3_S_PA
    }
}

/// What a test's interval rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntervalBasis {
    /// The estimator's cross-validation on simulated samples: covers what its training set
    /// draws (for the thesis's set, the noise but no model mismatch, so too narrow for real
    /// logs; for the default, pumps as far from the model as the rig's `harsh` ones).
    SimulatedOnly,
    /// Calibrated on labelled logs ([`LogCalibration`]).
    CalibratedOnLogs,
    /// Read at how far the pump type's fleet is from the model ([`SpreadCalibration`]):
    /// simulated tests, no labelled log.
    FleetSpread,
}

/// One usable step's signals on the estimator's grid (filtered, SI), as the analysis of a log
/// hands them to an estimator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepWindow {
    /// The step's number in the analysis's steps (`assessment::LogAnalysis::steps`).
    pub step: usize,
    /// The signals present in the log, on the grid.
    pub sample: GridSample,
}

/// What a step estimator is to its callers: the assessment, the trials and the service read a
/// test's windows through this, whichever method stands behind it.
pub trait StepEstimator {
    /// The window it reads.
    fn grid(&self) -> Grid;
    /// The signals it needs.
    fn signals(&self) -> &[Signal];
    /// One step's estimate of the target.
    fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError>;
    /// Half-width and level of a whole test's interval around its estimate `value` (from the
    /// step estimates `steps`), and what the width rests on.
    fn test_interval(&self, steps: &[Prediction], value: f64) -> (f64, f64, IntervalBasis);
    /// The targets it was trained on, smallest and largest, when it was trained.
    fn target_range(&self) -> Option<(f64, f64)>;
}

/// A small PCA estimator and its training set for unit tests: 60 samples of the thesis's set,
/// 5 folds, at most 10 components (its accuracy does not matter to them).
#[cfg(all(test, feature = "solver"))]
pub(crate) fn small_for_tests() -> (crate::dataset::Dataset, Estimator) {
    let no = std::sync::atomic::AtomicBool::new(false);
    let config = crate::dataset::DatasetConfig {
        samples: 60,
        ..crate::dataset::DatasetConfig::default()
    };
    let ds = crate::dataset::generate(&config, &|_| {}, &no).expect("the thesis's set simulates");
    let config = TrainConfig {
        folds: 5,
        max_pcs: 10,
        ..TrainConfig::default()
    };
    let est = train(&ds, &config, &|_| {}, &no).expect("60 samples train");
    (ds, est)
}

impl StepEstimator for Estimator {
    fn grid(&self) -> Grid {
        self.grid
    }
    fn signals(&self) -> &[Signal] {
        &self.signals
    }
    fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError> {
        Estimator::predict(self, sample)
    }
    fn test_interval(&self, steps: &[Prediction], value: f64) -> (f64, f64, IntervalBasis) {
        let nominal_steps = steps.iter().filter(|s| s.nominal_model).count();
        match (&self.log_calibration, &self.nominal) {
            (Some(c), _) => (c.half_width, c.level, IntervalBasis::CalibratedOnLogs),
            // Most steps are the type's model: the test is read, and bounded, by the thesis's
            // estimator.
            (None, Some(branch)) if 2 * nominal_steps > steps.len() => {
                branch.estimator.test_interval(steps, value)
            }
            (None, _) => (
                local::half_width_at(&self.experts, value).unwrap_or(self.interval_half_width),
                self.training.interval_level,
                IntervalBasis::SimulatedOnly,
            ),
        }
    }
    fn target_range(&self) -> Option<(f64, f64)> {
        self.target_range
    }
}
