//! What to train: the signals and their feature domain, the target factor, the component
//! ranking, the noise augmentation and the whole training config.

use crate::estimator::local::LocalConfig;
use crate::grid::Signal;
use crate::params::Factors;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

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
    /// MODEL.md's noise augmentation with the transducer offsets widened to ±0.5 MPa and ±0.35°,
    /// 1.5 × the `harsh` rig's ±1 % of full scale (5000 psi, 25°): MODEL.md's ±0.2 MPa is
    /// narrower than a sloppy rig's offsets, and what an estimator never saw in training it
    /// reads as leakage. Chosen on the rig logs from seed 10000 (50 per level), where it took
    /// the harsh-set estimator's `harsh` RMSE from 0.070 to 0.060 and its `typical` one from
    /// 0.031 to 0.029.
    pub fn wide_offsets() -> Self {
        let mut noise = Self::default();
        noise.bias_half_width.ps = 0.5e6;
        noise.bias_half_width.pcp = 0.5e6;
        noise.bias_half_width.phi = 0.35f64.to_radians();
        noise
    }

    /// The measurement errors of the virtual rig's instruments at `level`, as a noise
    /// augmentation: its transducer gain σ and offsets (of the default transducers' full scale,
    /// [`SensorSpec`](crate::rig::SensorSpec)), and white noise of the size the filtered ripple leaves (0.04 MPa,
    /// 0.02°). For scoring on simulated steps as a rig would record them (the model fit's
    /// simulated test interval), not for training.
    pub fn rig_instruments(level: crate::rig::Mismatch) -> Self {
        let (spec, sensors) = (level.spec(), crate::rig::SensorSpec::default());
        let offset = |t: crate::rig::Transducer| spec.offset_half_width_fs * (t.max - t.min);
        Self {
            gain_sigma: PerSignal::all(spec.gain_sigma),
            bias_half_width: PerSignal {
                ps: offset(sensors.ps),
                pcp: offset(sensors.pcp),
                phi: offset(sensors.phi),
            },
            noise_sigma: PerSignal {
                ps: 0.04e6,
                pcp: 0.04e6,
                phi: 0.02f64.to_radians(),
            },
            seed: 99,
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
    /// The weight, in (0, 1], of the plateau baseline ([`crate::estimator::plateau`], its line fitted on
    /// the same set) in each step's estimate beside this estimator's (`None`: this estimator
    /// alone). The baseline reads only the steady levels, so it errs on other pumps than the
    /// windows' map does; the blend is what holds on both virtual rigs (`docs/assessment.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau_weight: Option<f64>,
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
            plateau_weight: None,
            seed: 1,
        }
    }
}
