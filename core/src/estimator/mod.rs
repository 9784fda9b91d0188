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
//! follows the curvature that one linear map over the whole factor box cannot; and the plateau
//! baseline ([`plateau`]). All read a step's windows through [`StepEstimator`].

pub mod local;
#[cfg(feature = "solver")]
pub mod model_fit;
pub mod plateau;
pub mod recipe;

pub use local::{LocalConfig, LocalExpert};
pub use recipe::Recipe;

use crate::dataset::{Dataset, Progress};
use crate::grid::{Grid, Signal};
use crate::params::{Factors, R_SLOPE_MEDIAN_M3_S_PA};
use crate::pca::{Pca, PcaError, Standardiser, pearson};
use faer::Mat;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Version of the serialised [`Estimator`]; bumped on any incompatible change.
pub const FORMAT_VERSION: u32 = 1;

/// How signals become features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Domain {
    /// The grid samples themselves.
    #[default]
    Time,
    /// The magnitude of the real FFT of each Hann-windowed signal (thesis Fig. 4.15).
    Frequency,
}

/// How principal components are ordered before taking the top k.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ranking {
    /// By |Pearson correlation| of the scores with the target (thesis 4.4).
    #[default]
    Correlation,
    /// By explained variance (plain PCA regression), for comparison.
    Variance,
}

/// The factor to estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// Leakage factor Y_rslope.
    #[default]
    RSlope,
    /// Y_bps.
    BetaPs,
    /// Y_bl.
    BetaL,
    /// Y_bcp.
    BetaCp,
}

impl Target {
    /// The target's value in a factor set.
    pub fn of(self, f: &Factors) -> f64 {
        match self {
            Target::RSlope => f.r_slope,
            Target::BetaPs => f.beta_ps,
            Target::BetaL => f.beta_l,
            Target::BetaCp => f.beta_cp,
        }
    }
}

/// One value per signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerSignal {
    /// For P_s (Pa, or dimensionless for gains).
    pub ps: f64,
    /// For P_cp (Pa, or dimensionless).
    pub pcp: f64,
    /// For φ (rad, or dimensionless).
    pub phi: f64,
}

impl PerSignal {
    /// The value for `s`.
    pub fn get(&self, s: Signal) -> f64 {
        match s {
            Signal::Ps => self.ps,
            Signal::Pcp => self.pcp,
            Signal::Phi => self.phi,
        }
    }

    /// The same value for all three.
    pub fn all(v: f64) -> Self {
        Self {
            ps: v,
            pcp: v,
            phi: v,
        }
    }
}

/// Noise added to training samples (thesis 4.8.3, 5.5): per sample and signal a gain
/// ~ N(1, σ_gain) and a bias ~ U(±half-width), and per point white noise ~ N(0, σ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Standard deviation of the gain, dimensionless.
    pub gain_sigma: PerSignal,
    /// Half-width of the uniform bias, in each signal's unit (Pa, Pa, rad).
    pub bias_half_width: PerSignal,
    /// Standard deviation of the white noise, in each signal's unit.
    pub noise_sigma: PerSignal,
    /// Seed.
    pub seed: u64,
}

impl Default for NoiseConfig {
    /// `MODEL.md`'s defaults: gain σ 0.05; bias ±0.2 MPa / ±0.2°; noise σ 0.05 MPa / 0.05°.
    fn default() -> Self {
        Self {
            gain_sigma: PerSignal::all(0.05),
            bias_half_width: PerSignal {
                ps: 0.2e6,
                pcp: 0.2e6,
                phi: 0.2f64.to_radians(),
            },
            noise_sigma: PerSignal {
                ps: 0.05e6,
                pcp: 0.05e6,
                phi: 0.05f64.to_radians(),
            },
            seed: 17,
        }
    }
}

impl NoiseConfig {
    /// Add this noise to one sample's signal (in place), drawing from `rng`.
    pub fn apply(&self, signal: Signal, values: &mut [f64], rng: &mut ChaCha8Rng) {
        let gain = 1.0 + self.gain_sigma.get(signal) * standard_normal(rng);
        let hw = self.bias_half_width.get(signal);
        let bias = if hw > 0.0 {
            rng.random_range(-hw..=hw)
        } else {
            0.0
        };
        let sigma = self.noise_sigma.get(signal);
        for v in values.iter_mut() {
            *v = gain * *v
                + bias
                + if sigma > 0.0 {
                    sigma * standard_normal(rng)
                } else {
                    0.0
                };
        }
    }
}

fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    Normal::new(0.0, 1.0).expect("unit normal").sample(rng)
}

/// How to train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Signals used, any non-empty subset of {Ps, Pcp, φ}.
    pub signals: Vec<Signal>,
    /// Time or frequency features.
    pub domain: Domain,
    /// The factor to estimate.
    pub target: Target,
    /// Component ordering.
    pub ranking: Ranking,
    /// Folds of the cross-validation.
    pub folds: usize,
    /// Largest k tried.
    pub max_pcs: usize,
    /// Noise augmentation of the training samples (None: clean).
    pub noise: Option<NoiseConfig>,
    /// Nominal coverage of the prediction interval, 0–1.
    pub interval_level: f64,
    /// Local experts to train beside the global estimator (`None`: the thesis's one linear
    /// map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local: Option<LocalConfig>,
    /// Seed of the fold assignment.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            signals: Signal::ALL.to_vec(),
            domain: Domain::Time,
            target: Target::RSlope,
            ranking: Ranking::Correlation,
            folds: 10,
            max_pcs: 100,
            noise: None,
            interval_level: 0.9,
            local: None,
            seed: 1,
        }
    }
}

/// Cross-validation result for one k.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CvPoint {
    /// Number of ranked components used.
    pub k: usize,
    /// Root-mean-square error of the target factor over all held-out samples.
    pub rmse: f64,
    /// Standard error of the per-fold RMSE.
    pub rmse_se: f64,
    /// Split-conformal half-width at the configured level from all out-of-fold residuals.
    pub interval_half_width: f64,
    /// Fraction of held-out samples inside an interval calibrated on the other folds.
    pub interval_coverage: f64,
}

/// The cross-validation curve and the choice of k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// One point per k = 1 … max.
    pub points: Vec<CvPoint>,
    /// k with the lowest RMSE.
    pub best_k: usize,
    /// The chosen k: the smallest whose RMSE is within one standard error of the best.
    pub chosen_k: usize,
    /// The rule that chose it.
    pub rule: String,
    /// Fraction of variance per component of the final PCA (up to max_pcs).
    pub explained_variance_ratio: Vec<f64>,
    /// |correlation| with the target of each component of the final PCA, in variance order.
    pub correlations: Vec<f64>,
    /// Samples used.
    pub samples: usize,
}

impl CvReport {
    /// The CV point for `k`.
    pub fn at(&self, k: usize) -> Option<&CvPoint> {
        self.points.get(k.checked_sub(1)?)
    }
}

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

/// The signals of one test on the estimator's grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridSample {
    /// The grid the signals are on.
    pub grid: Grid,
    /// P_s on the grid, Pa.
    pub ps_pa: Option<Vec<f64>>,
    /// P_cp on the grid, Pa.
    pub pcp_pa: Option<Vec<f64>>,
    /// φ on the grid, rad.
    pub phi_rad: Option<Vec<f64>>,
}

impl GridSample {
    /// Sample `i` of a dataset.
    pub fn from_dataset(ds: &Dataset, i: usize) -> Self {
        Self {
            grid: ds.config.grid,
            ps_pa: Some(ds.signal(i, Signal::Ps).to_vec()),
            pcp_pa: Some(ds.signal(i, Signal::Pcp).to_vec()),
            phi_rad: Some(ds.signal(i, Signal::Phi).to_vec()),
        }
    }

    /// The values of one signal, if present.
    pub fn get(&self, s: Signal) -> Option<&[f64]> {
        match s {
            Signal::Ps => self.ps_pa.as_deref(),
            Signal::Pcp => self.pcp_pa.as_deref(),
            Signal::Phi => self.phi_rad.as_deref(),
        }
    }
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
}

impl Prediction {
    /// For a leakage estimator: R_slope, m³/(s·Pa).
    pub fn r_slope_m3_s_pa(&self) -> f64 {
        self.value * R_SLOPE_MEDIAN_M3_S_PA
    }
}

/// A trained estimator (the artifact the server stores).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Estimator {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// The grid samples must be on.
    pub grid: Grid,
    /// Signals, in concatenation order.
    pub signals: Vec<Signal>,
    /// Feature domain.
    pub domain: Domain,
    /// Estimated factor.
    pub target: Target,
    /// Normalisation of the feature columns.
    pub standardiser: Standardiser,
    /// The used components, ranked: `k` directions of `n_features` values each, direction-major.
    pub basis: Vec<f64>,
    /// Regression weight per used component.
    pub weights: Vec<f64>,
    /// Regression intercept (mean target of the training set).
    pub intercept: f64,
    /// Components used.
    pub k: usize,
    /// Prediction-interval half-width (target units) at `training.interval_level`.
    pub interval_half_width: f64,
    /// How it was trained.
    pub training: TrainConfig,
    /// Smallest and largest target over the training set, target units: estimates outside it
    /// extrapolate (absent in artifacts from before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_range: Option<(f64, f64)>,
    /// Cross-validation metrics.
    pub cv: CvReport,
    /// The interval of a whole test's estimate, calibrated on labelled logs (absent until
    /// [`Estimator::with_log_calibration`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_calibration: Option<LogCalibration>,
    /// Local experts blended by this estimator's estimate (empty: this estimator alone, as the
    /// thesis's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub experts: Vec<LocalExpert>,
    /// SHA-256 of the JSON of everything else (hex).
    pub content_hash: String,
    /// The pipeline folded into one linear form `offset + coefficients·x` (derived, not stored).
    #[serde(skip)]
    folded: std::sync::OnceLock<(f64, Vec<f64>)>,
}

/// How a test's estimate (the median over its steps) errs on labelled logs, and the
/// split-conformal half-width that follows. The interval from cross-validation covers the
/// simulated training noise only; a real rig adds model mismatch (a bias shared by all steps of
/// one pump), so the interval of a test is calibrated on logs whose leakage is known.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogCalibration {
    /// Half-width of the test's interval at `level`, target units.
    pub half_width: f64,
    /// Nominal coverage, 0–1.
    pub level: f64,
    /// Labelled logs used.
    pub logs: usize,
    /// Mean error (estimate − truth) on them, reported, not corrected.
    pub bias: f64,
    /// RMSE on them.
    pub rmse: f64,
    /// What the logs were (e.g. "40 rig logs, mismatch typical, seeds 20000–20039").
    pub description: String,
}

/// A test-level calibration cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The level is not a coverage.
    #[error("the calibration level {level} is not a coverage in (0, 1)")]
    Level { level: f64 },
    /// Too few labelled tests for the level.
    #[error(
        "{got} labelled tests cannot calibrate a {:.0} % interval: split-conformal needs at least {needed}",
        .level * 100.0
    )]
    TooFewTests {
        got: usize,
        needed: usize,
        level: f64,
    },
    /// An error is NaN or infinite.
    #[error("the error of labelled test {index} is {value}, not a finite number")]
    NonFinite { index: usize, value: f64 },
}

impl LogCalibration {
    /// The fewest labelled tests that calibrate a `level` interval: ⌈level / (1 − level)⌉, so
    /// that the conformal rank ⌈(n + 1)·level⌉ is one of the n errors (9 at 0.9).
    pub fn min_tests(level: f64) -> Result<usize, CalibrationError> {
        if !(level > 0.0 && level < 1.0) {
            return Err(CalibrationError::Level { level });
        }
        // The small allowance keeps 0.9 / 0.1 = 9.000000000000002 at 9.
        Ok(((level / (1.0 - level)) - 1e-9).ceil().max(1.0) as usize)
    }

    /// From the errors (estimate − truth) of labelled tests.
    pub fn from_errors(
        errors: &[f64],
        level: f64,
        description: String,
    ) -> Result<Self, CalibrationError> {
        let needed = Self::min_tests(level)?;
        if errors.len() < needed {
            return Err(CalibrationError::TooFewTests {
                got: errors.len(),
                needed,
                level,
            });
        }
        if let Some((index, &value)) = errors.iter().enumerate().find(|(_, e)| !e.is_finite()) {
            return Err(CalibrationError::NonFinite { index, value });
        }
        let n = errors.len() as f64;
        let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
        Ok(Self {
            half_width: conformal_half_width(&mut abs, level),
            level,
            logs: errors.len(),
            bias: errors.iter().sum::<f64>() / n,
            rmse: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            description,
        })
    }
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
    /// Half-width and level of a whole test's interval around its estimate `value`, and what
    /// the width rests on.
    fn test_interval(&self, value: f64) -> (f64, f64, crate::assessment::IntervalBasis);
    /// The targets it was trained on, smallest and largest, when it was trained.
    fn target_range(&self) -> Option<(f64, f64)>;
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
    fn test_interval(&self, value: f64) -> (f64, f64, crate::assessment::IntervalBasis) {
        use crate::assessment::IntervalBasis;
        match &self.log_calibration {
            Some(c) => (c.half_width, c.level, IntervalBasis::CalibratedOnLogs),
            None => (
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

/// Feature vector of one sample: its signals in order, as samples or spectra.
pub fn features(
    mut get: impl FnMut(Signal) -> Vec<f64>,
    signals: &[Signal],
    domain: Domain,
) -> Vec<f64> {
    let mut out = Vec::new();
    for &s in signals {
        let v = get(s);
        match domain {
            Domain::Time => out.extend_from_slice(&v),
            Domain::Frequency => out.extend(windowed_magnitude(&v)),
        }
    }
    out
}

/// One-sided magnitude of the real FFT of the Hann-windowed, mean-removed signal.
fn windowed_magnitude(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut input: Vec<f64> = v
        .iter()
        .enumerate()
        .map(|(i, x)| {
            (x - mean) * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        })
        .collect();
    let mut spectrum = fft.make_output_vec();
    fft.process(&mut input, &mut spectrum)
        .expect("buffer sizes come from the plan");
    spectrum.iter().map(|c| c.norm() / n as f64).collect()
}

/// Feature matrix and target of a dataset, with optional noise (seeded per sample).
pub fn design_matrix(ds: &Dataset, config: &TrainConfig) -> (Mat<f64>, Vec<f64>) {
    let rows: Vec<Vec<f64>> = (0..ds.len())
        .map(|i| {
            let mut rng = config.noise.map(|n| {
                let mut r = ChaCha8Rng::seed_from_u64(n.seed);
                r.set_stream(i as u64);
                r
            });
            features(
                |s| {
                    let mut v = ds.signal(i, s).to_vec();
                    if let (Some(noise), Some(rng)) = (config.noise.as_ref(), rng.as_mut()) {
                        noise.apply(s, &mut v, rng);
                    }
                    v
                },
                &config.signals,
                config.domain,
            )
        })
        .collect();
    let p = rows.first().map_or(0, Vec::len);
    let x = Mat::from_fn(rows.len(), p, |i, j| rows[i][j]);
    let y = ds.factors.iter().map(|f| config.target.of(f)).collect();
    (x, y)
}

/// RMSE of an estimator's target on every sample of `ds`, each with `noise` added (seeded per
/// sample) — for scoring on held-out data. NaN when `ds` is on another grid than the estimator.
pub fn evaluate(est: &Estimator, ds: &Dataset, noise: Option<NoiseConfig>) -> f64 {
    let config = TrainConfig {
        signals: est.signals.clone(),
        domain: est.domain,
        target: est.target,
        noise,
        ..TrainConfig::default()
    };
    let (x, y) = design_matrix(ds, &config);
    let mut row = vec![0.0; x.ncols()];
    let se: f64 = (0..y.len())
        .map(|i| {
            for (j, r) in row.iter_mut().enumerate() {
                *r = x[(i, j)];
            }
            // NaN when the dataset's grid does not fit the estimator.
            est.predict_features(&row)
                .map_or(f64::NAN, |p| (p.value - y[i]).powi(2))
        })
        .sum();
    (se / y.len().max(1) as f64).sqrt()
}

/// A fitted pipeline for all k at once: normalisation, PCA, ranking, decoupled weights.
struct Fit {
    standardiser: Standardiser,
    pca: Pca,
    /// Component indices in ranked order.
    order: Vec<usize>,
    /// Weight of each component (variance order).
    weights: Vec<f64>,
    intercept: f64,
    correlations: Vec<f64>,
}

/// `f(0)`, …, `f(n − 1)` in order; on the rayon pool when the core is built with its solvers
/// (natively), one after the other in the browser build.
fn in_parallel<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    #[cfg(feature = "solver")]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(f).collect()
    }
    #[cfg(not(feature = "solver"))]
    {
        (0..n).map(f).collect()
    }
}

fn fit_all(
    x: &Mat<f64>,
    y: &[f64],
    ranking: Ranking,
    max_pcs: usize,
) -> Result<Fit, EstimatorError> {
    let standardiser = Standardiser::fit(x.as_ref());
    let z = standardiser.transform(x.as_ref());
    let pca = Pca::fit_leading(z.as_ref(), max_pcs, 0x5eed)?;
    let r = pca.singular_values.len();
    let n = y.len();
    let intercept = y.iter().sum::<f64>() / n as f64;
    let mut correlations = Vec::with_capacity(r);
    let mut weights = Vec::with_capacity(r);
    for j in 0..r {
        let t: Vec<f64> = (0..n).map(|i| pca.scores[(i, j)]).collect();
        correlations.push(pearson(&t, y).abs());
        let s2 = pca.singular_values[j].powi(2);
        weights.push(
            t.iter()
                .zip(y)
                .map(|(a, b)| a * (b - intercept))
                .sum::<f64>()
                / s2,
        );
    }
    let mut order: Vec<usize> = (0..r).collect();
    if ranking == Ranking::Correlation {
        order.sort_by(|&a, &b| correlations[b].total_cmp(&correlations[a]));
    }
    order.truncate(max_pcs.min(r));
    Ok(Fit {
        standardiser,
        pca,
        order,
        weights,
        intercept,
        correlations,
    })
}

impl Fit {
    /// Predictions of one feature row for every k = 1 … order.len().
    fn predict_all_k(&self, row: &[f64]) -> Vec<f64> {
        let z: Vec<f64> = row
            .iter()
            .enumerate()
            .map(|(j, v)| self.standardiser.apply(j, *v))
            .collect();
        let mut acc = self.intercept;
        self.order
            .iter()
            .map(|&c| {
                let dir = self.pca.directions.col(c);
                let score: f64 = z.iter().zip(dir.iter()).map(|(zi, d)| zi * d).sum();
                acc += self.weights[c] * score;
                acc
            })
            .collect()
    }
}

/// Split-conformal half-width: the ⌈(n+1)·level⌉-th smallest absolute residual (the largest
/// when there are too few residuals for the level; training requires ≥ 2 per fold anyway).
pub fn conformal_half_width(abs_residuals: &mut [f64], level: f64) -> f64 {
    abs_residuals.sort_by(f64::total_cmp);
    let n = abs_residuals.len();
    let rank = (((n + 1) as f64) * level).ceil() as usize;
    abs_residuals
        .get(rank.clamp(1, n.max(1)) - 1)
        .copied()
        .unwrap_or(0.0)
}

/// Train with K-fold CV over k, then refit on all samples at the chosen k.
pub fn train(
    ds: &Dataset,
    config: &TrainConfig,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Estimator, EstimatorError> {
    let bad = |field, reason: String| Err(EstimatorError::InvalidConfig { field, reason });
    ds.validate()?;
    if config.signals.is_empty() {
        return bad("signals", "must name at least one signal".into());
    }
    if config.folds < 2 {
        return bad(
            "folds",
            format!("must be at least 2 (got {})", config.folds),
        );
    }
    if config.max_pcs == 0 {
        return bad("max_pcs", "must be at least 1".into());
    }
    if let Some(local) = &config.local {
        local.validate()?;
    }
    if !(config.interval_level > 0.0 && config.interval_level < 1.0) {
        return bad(
            "interval_level",
            format!("must be in (0, 1) (got {})", config.interval_level),
        );
    }
    let needed = 2 * config.folds;
    if ds.len() < needed {
        return Err(EstimatorError::TooFewSamples {
            needed,
            got: ds.len(),
            folds: config.folds,
        });
    }
    let (x, y) = design_matrix(ds, config);
    let n = y.len();
    // Progress counts the folds, the final fit and each local expert.
    let total = config.folds + 1 + config.local.map_or(0, |l| l.experts);

    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut ChaCha8Rng::seed_from_u64(config.seed));
    let mut fold_of = vec![0usize; n];
    for (pos, &i) in perm.iter().enumerate() {
        fold_of[i] = pos % config.folds;
    }

    // Out-of-fold residuals per sample and k (k limited by the smallest fold's rank). The folds
    // are independent, so they run in parallel; each one's result does not depend on the order.
    let folds_done = AtomicUsize::new(0);
    let per_fold = in_parallel(config.folds, |f| {
        if cancel.load(Ordering::Relaxed) {
            return Err(EstimatorError::Cancelled);
        }
        let train_idx: Vec<usize> = (0..n).filter(|&i| fold_of[i] != f).collect();
        let xt = Mat::from_fn(train_idx.len(), x.ncols(), |i, j| x[(train_idx[i], j)]);
        let yt: Vec<f64> = train_idx.iter().map(|&i| y[i]).collect();
        let fit = fit_all(&xt, &yt, config.ranking, config.max_pcs)?;
        let held_out: Vec<(usize, Vec<f64>)> = (0..n)
            .filter(|&i| fold_of[i] == f)
            .map(|i| {
                let row: Vec<f64> = (0..x.ncols()).map(|j| x[(i, j)]).collect();
                let r = fit
                    .predict_all_k(&row)
                    .into_iter()
                    .map(|p| p - y[i])
                    .collect();
                (i, r)
            })
            .collect();
        let done = folds_done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(Progress { done, total });
        Ok(held_out)
    });
    let mut residuals: Vec<Vec<f64>> = vec![Vec::new(); n];
    for fold in per_fold {
        for (i, r) in fold? {
            residuals[i] = r;
        }
    }
    let k_max = residuals.iter().map(Vec::len).min().unwrap_or(0);
    let mut points = Vec::with_capacity(k_max);
    for k in 0..k_max {
        let mut fold_sq = vec![(0.0, 0usize); config.folds];
        for i in 0..n {
            let e = &mut fold_sq[fold_of[i]];
            e.0 += residuals[i][k].powi(2);
            e.1 += 1;
        }
        let total_sq: f64 = fold_sq.iter().map(|e| e.0).sum();
        let rmse = (total_sq / n as f64).sqrt();
        let fold_rmse: Vec<f64> = fold_sq
            .iter()
            .map(|(s, c)| (s / *c as f64).sqrt())
            .collect();
        let mean = fold_rmse.iter().sum::<f64>() / config.folds as f64;
        let var =
            fold_rmse.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (config.folds - 1) as f64;
        let mut all_abs: Vec<f64> = residuals.iter().map(|r| r[k].abs()).collect();
        let half_width = conformal_half_width(&mut all_abs, config.interval_level);
        let mut covered = 0usize;
        for f in 0..config.folds {
            let mut others: Vec<f64> = (0..n)
                .filter(|&i| fold_of[i] != f)
                .map(|i| residuals[i][k].abs())
                .collect();
            let q = conformal_half_width(&mut others, config.interval_level);
            covered += (0..n)
                .filter(|&i| fold_of[i] == f && residuals[i][k].abs() <= q)
                .count();
        }
        points.push(CvPoint {
            k: k + 1,
            rmse,
            rmse_se: (var / config.folds as f64).sqrt(),
            interval_half_width: half_width,
            interval_coverage: covered as f64 / n as f64,
        });
    }
    let best = points
        .iter()
        .min_by(|a, b| a.rmse.total_cmp(&b.rmse))
        .copied()
        .ok_or(EstimatorError::TooFewSamples {
            needed,
            got: n,
            folds: config.folds,
        })?;
    let chosen = points
        .iter()
        .find(|p| p.rmse <= best.rmse + best.rmse_se)
        .copied()
        .unwrap_or(best);

    if cancel.load(Ordering::Relaxed) {
        return Err(EstimatorError::Cancelled);
    }
    let fit = fit_all(&x, &y, config.ranking, config.max_pcs)?;
    progress(Progress {
        done: config.folds + 1,
        total,
    });
    let k = chosen.k.min(fit.order.len());
    let p = x.ncols();
    let used = &fit.order[..k];
    let mut basis = Vec::with_capacity(k * p);
    for &c in used {
        basis.extend((0..p).map(|i| fit.pca.directions[(i, c)]));
    }
    let ratio = fit.pca.explained_variance_ratio();
    let mut est = Estimator {
        format_version: FORMAT_VERSION,
        grid: ds.config.grid,
        signals: config.signals.clone(),
        domain: config.domain,
        target: config.target,
        standardiser: fit.standardiser.clone(),
        basis,
        weights: used.iter().map(|&c| fit.weights[c]).collect(),
        intercept: fit.intercept,
        k,
        interval_half_width: chosen.interval_half_width,
        training: config.clone(),
        target_range: Some(
            y.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                }),
        ),
        cv: CvReport {
            points,
            best_k: best.k,
            chosen_k: k,
            rule: "smallest k whose CV RMSE is within one standard error of the minimum".into(),
            explained_variance_ratio: ratio.into_iter().take(config.max_pcs).collect(),
            correlations: fit
                .correlations
                .iter()
                .copied()
                .take(config.max_pcs)
                .collect(),
            samples: n,
        },
        log_calibration: None,
        experts: Vec::new(),
        content_hash: String::new(),
        folded: Default::default(),
    };
    if let (Some(local), Some(range)) = (&config.local, est.target_range) {
        let report = |p: Progress| {
            progress(Progress {
                done: config.folds + 1 + p.done,
                total,
            })
        };
        est.experts = local::train_experts(ds, config, local, range, &report, cancel)?;
    }
    est.content_hash = est.compute_hash();
    Ok(est)
}

impl Estimator {
    fn compute_hash(&self) -> String {
        let unhashed = Estimator {
            content_hash: String::new(),
            ..self.clone()
        };
        let bytes = serde_json::to_vec(&unhashed).expect("an estimator always serialises");
        Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }

    /// This estimator with a test-level interval calibrated on labelled logs (re-hashed).
    pub fn with_log_calibration(mut self, calibration: LogCalibration) -> Self {
        self.log_calibration = Some(calibration);
        self.content_hash = self.compute_hash();
        self
    }

    /// Features per sample.
    pub fn n_features(&self) -> usize {
        self.standardiser.mean.len()
    }

    /// Serialise as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an estimator always serialises")
    }

    /// Load from JSON, checking version, hash and internal consistency.
    pub fn from_json(text: &str) -> Result<Self, ArtifactError> {
        #[derive(Deserialize)]
        struct Header {
            format_version: u32,
        }
        let header: Header =
            serde_json::from_str(text).map_err(|e| ArtifactError::Malformed(e.to_string()))?;
        if header.format_version != FORMAT_VERSION {
            return Err(ArtifactError::Version {
                expected: FORMAT_VERSION,
                got: header.format_version,
            });
        }
        let est: Estimator =
            serde_json::from_str(text).map_err(|e| ArtifactError::Malformed(e.to_string()))?;
        let computed = est.compute_hash();
        if computed != est.content_hash {
            return Err(ArtifactError::HashMismatch {
                stored: est.content_hash.clone(),
                computed,
            });
        }
        est.check()?;
        Ok(est)
    }

    /// The checks of [`Estimator::from_json`] past the hash (which anyone can recompute): sizes
    /// that fit the grid and signals, positive scales, finite numbers, levels in (0, 1).
    fn check(&self) -> Result<(), ArtifactError> {
        let bad = |field, reason: String| Err(ArtifactError::Inconsistent { field, reason });
        let g = self.grid;
        if g.points < 3 || !(g.t_step_s >= 0.0 && g.t_end_s > g.t_step_s && g.t_end_s.is_finite()) {
            return bad(
                "grid",
                format!("needs ≥ 3 points and 0 ≤ t_step < t_end (got {g:?})"),
            );
        }
        if self.signals.is_empty() {
            return bad("signals", "must name at least one signal".into());
        }
        let p = self.n_features();
        let expected = features(|_| vec![0.0; g.len()], &self.signals, self.domain).len();
        if p != expected {
            return bad(
                "standardiser.mean",
                format!(
                    "has {p} values; {} {:?}-domain signals on a grid of {} points give {expected}",
                    self.signals.len(),
                    self.domain,
                    g.len()
                ),
            );
        }
        let sizes = [
            ("standardiser.scale", self.standardiser.scale.len(), p),
            ("weights", self.weights.len(), self.k),
            ("basis", self.basis.len(), self.k * p),
        ];
        if self.k == 0 {
            return bad("k", "must be at least 1".into());
        }
        for (field, got, want) in sizes {
            if got != want {
                return bad(
                    field,
                    format!(
                        "has {got} values, expected {want} (k = {}, {p} features)",
                        self.k
                    ),
                );
            }
        }
        if let Some(v) = self
            .standardiser
            .scale
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return bad(
                "standardiser.scale",
                format!("holds {v}; scales must be positive"),
            );
        }
        let finite = [
            ("standardiser.mean", &self.standardiser.mean[..]),
            ("basis", &self.basis[..]),
            ("weights", &self.weights[..]),
            ("intercept", std::slice::from_ref(&self.intercept)),
        ];
        for (field, values) in finite {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return bad(field, format!("holds {v}, not a finite number"));
            }
        }
        let level = |field, level: f64, half_width: f64| {
            if !(level > 0.0 && level < 1.0) {
                return bad(
                    field,
                    format!("is {level}; a coverage level lies in (0, 1)"),
                );
            }
            if !(half_width.is_finite() && half_width >= 0.0) {
                return bad(
                    field,
                    format!("has a half-width of {half_width}; it must be ≥ 0"),
                );
            }
            Ok(())
        };
        level(
            "training.interval_level",
            self.training.interval_level,
            self.interval_half_width,
        )?;
        if let Some(c) = &self.log_calibration {
            level("log_calibration.level", c.level, c.half_width)?;
        }
        if let Some((lo, hi)) = self.target_range
            && !(lo.is_finite() && hi.is_finite() && lo <= hi)
        {
            return bad(
                "target_range",
                format!("is ({lo}, {hi}); expected min ≤ max"),
            );
        }
        let mut previous = f64::NEG_INFINITY;
        for e in &self.experts {
            let same = e.estimator.grid == self.grid
                && e.estimator.signals == self.signals
                && e.estimator.domain == self.domain
                && e.estimator.target == self.target
                && e.estimator.experts.is_empty();
            if !same {
                return bad(
                    "experts",
                    format!(
                        "the expert at {} reads other windows or signals than the estimator, or has experts of its own",
                        e.centre
                    ),
                );
            }
            if !(e.centre.is_finite() && e.centre > previous) {
                return bad(
                    "experts",
                    format!("centres must increase (got {} after {previous})", e.centre),
                );
            }
            previous = e.centre;
            e.estimator.check()?;
        }
        Ok(())
    }

    /// Estimate the target of one sample.
    pub fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError> {
        if sample.grid != self.grid {
            return Err(PredictError::GridMismatch {
                expected: self.grid,
                got: sample.grid,
            });
        }
        let m = self.grid.len();
        for &s in &self.signals {
            let v = sample.get(s).ok_or(PredictError::MissingSignal(s))?;
            if v.len() != m {
                return Err(PredictError::LengthMismatch {
                    signal: s,
                    expected: m,
                    got: v.len(),
                });
            }
            if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                return Err(PredictError::NonFinite { signal: s, index });
            }
        }
        let row = features(
            |s| sample.get(s).map(<[f64]>::to_vec).unwrap_or_default(),
            &self.signals,
            self.domain,
        );
        let global = self.predict_features(&row)?;
        if self.experts.is_empty() {
            return Ok(global);
        }
        local::predict(&self.experts, &global, sample)
    }

    /// Estimate from a feature row already built by [`features`].
    pub fn predict_features(&self, row: &[f64]) -> Result<Prediction, PredictError> {
        if row.len() != self.n_features() {
            return Err(PredictError::FeatureCount {
                expected: self.n_features(),
                got: row.len(),
            });
        }
        let (offset, coefficients) = self.folded();
        let value = offset
            + row
                .iter()
                .zip(coefficients)
                .map(|(a, b)| a * b)
                .sum::<f64>();
        let h = self.interval_half_width;
        Ok(Prediction {
            value,
            lower: value - h,
            upper: value + h,
            level: self.training.interval_level,
        })
    }

    /// Standardisation, projection and weights are all linear: fold them once into
    /// `offset + Σ_j β_j·x_j` with `β_j = Σ_c w_c·d_cj / σ_j`.
    fn folded(&self) -> &(f64, Vec<f64>) {
        self.folded.get_or_init(|| {
            let p = self.n_features();
            let mut beta = vec![0.0; p];
            for (dir, w) in self.basis.chunks_exact(p).zip(&self.weights) {
                for (b, d) in beta.iter_mut().zip(dir) {
                    *b += w * d;
                }
            }
            let mut offset = self.intercept;
            for (j, b) in beta.iter_mut().enumerate() {
                *b /= self.standardiser.scale[j];
                offset -= *b * self.standardiser.mean[j];
            }
            (offset, beta)
        })
    }

    /// Estimate a batch.
    pub fn predict_batch(&self, samples: &[GridSample]) -> Vec<Result<Prediction, PredictError>> {
        samples.iter().map(|s| self.predict(s)).collect()
    }
}
