//! The trained estimator as a value: the [`Estimator`] artifact and its format version, the
//! test-level [`LogCalibration`], JSON with its content hash and the checks on loading, and
//! prediction through the pipeline folded into one linear form.

use super::config::{Domain, Target, TrainConfig};
use super::design::{GridSample, features};
use super::training::CvReport;
use crate::estimator::calibration::{LogCalibration, SpreadCalibration};
use crate::estimator::local::{self, LocalExpert};
use crate::estimator::nominal::NominalBranch;
use crate::estimator::plateau::PlateauBlend;
use crate::estimator::{ArtifactError, PredictError, Prediction};
use crate::grid::{Grid, Signal};
use crate::pca::Standardiser;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Version of the serialised [`Estimator`]; bumped on any incompatible change.
pub const FORMAT_VERSION: u32 = 1;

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
    /// The test interval by how far the type's pumps are from the model, read at its fleet
    /// ([`SpreadCalibration`]; absent: one interval whatever the fleet).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spread_calibration: Option<SpreadCalibration>,
    /// Local experts blended by this estimator's estimate (empty: this estimator alone, as the
    /// thesis's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub experts: Vec<LocalExpert>,
    /// The thesis's estimator for steps that are the pump type's model to within the noise
    /// ([`NominalBranch`]; absent: every step is read by this estimator).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal: Option<Box<NominalBranch>>,
    /// The plateau baseline blended into every step this estimator reads (not the nominal
    /// branch's: those read as the thesis's), [`TrainConfig::plateau_weight`]; absent: this
    /// estimator alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<Box<PlateauBlend>>,
    /// SHA-256 of the JSON of everything else (hex).
    pub content_hash: String,
    /// The pipeline folded into one linear form `offset + coefficients·x` (derived, not stored).
    #[serde(skip)]
    pub(in crate::estimator) folded: std::sync::OnceLock<(f64, Vec<f64>)>,
}

impl Estimator {
    pub(in crate::estimator) fn compute_hash(&self) -> String {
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

    /// This estimator with test intervals by its type's fleet (re-hashed).
    pub fn with_spread_calibration(mut self, calibration: SpreadCalibration) -> Self {
        self.spread_calibration = Some(calibration);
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
        est.verify()?;
        Ok(est)
    }

    /// The checks of [`Estimator::from_json`] on an estimator already parsed (one inside
    /// another artifact): its hash, then [`Estimator::check`]'s.
    pub(in crate::estimator) fn verify(&self) -> Result<(), ArtifactError> {
        let computed = self.compute_hash();
        if computed != self.content_hash {
            return Err(ArtifactError::HashMismatch {
                stored: self.content_hash.clone(),
                computed,
            });
        }
        self.check()
    }

    /// The checks of [`Estimator::from_json`] past the hash (which anyone can recompute): sizes
    /// that fit the grid and signals, positive scales, finite numbers, levels in (0, 1).
    pub(in crate::estimator) fn check(&self) -> Result<(), ArtifactError> {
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
        if let Some(c) = &self.spread_calibration {
            c.validate()
                .or_else(|e| bad("spread_calibration", e.to_string()))?;
            if c.setup.grid != self.grid {
                return bad(
                    "spread_calibration.setup.grid",
                    "differs from the estimator's grid".into(),
                );
            }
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
        if let Some(branch) = &self.nominal {
            branch.check(p)?;
        }
        if let Some(blend) = &self.plateau {
            blend
                .check(self.grid)
                .map_err(|reason| ArtifactError::Inconsistent {
                    field: "plateau",
                    reason,
                })?;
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
        if let Some(branch) = self.nominal.as_deref()
            && branch.fits(&row)
        {
            return Ok(Prediction {
                nominal_model: true,
                ..branch.estimator.predict_features(&row)?
            });
        }
        let global = self.predict_features(&row)?;
        let windows = if self.experts.is_empty() {
            global
        } else {
            local::predict(&self.experts, &global, sample)?
        };
        match self.plateau.as_deref() {
            Some(blend) => blend.blend(windows, sample),
            None => Ok(windows),
        }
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
            nominal_model: false,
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
