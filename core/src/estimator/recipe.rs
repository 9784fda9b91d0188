//! The recommended way to train an estimator for real pumps: which training set, which noise
//! augmentation and which experts, per signal set — as measured on labelled rig logs in
//! `docs/reproduction.md` ("Robustness to model mismatch") and argued in `docs/assessment.md`.
//!
//! The demo, the benchmarks and the dashboard's forms take their defaults from here, so the
//! recommendation is written down once.

use super::{LocalConfig, NoiseConfig};
use crate::dataset::{DatasetConfig, NuisanceRanges};
use crate::grid::Signal;
use crate::rig::Mismatch;

/// How to make the training set and train on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recipe {
    /// The spread of what real pumps vary to draw into the training set.
    pub nuisance: Mismatch,
    /// Noise augmentation of the training samples.
    pub noise: NoiseConfig,
    /// Local experts.
    pub local: LocalConfig,
    /// Samples of the nominal pump beside the nuisance draws, for the nominal branch
    /// ([`super::NominalBranch`]; 0: none).
    pub nominal_samples: usize,
    /// The plateau baseline's share in each step's estimate ([`super::TrainConfig::plateau_weight`];
    /// `None`: the windows' estimator alone).
    pub plateau_weight: Option<f64>,
}

impl Recipe {
    /// Samples of the training set's nuisance draws that the recommendation was measured with
    /// (the thesis's set size, MODEL.md).
    pub const SAMPLES: usize = 3000;

    /// The plateau baseline's share in the three-signal recipe's step estimates. Chosen by the
    /// worst case over both virtual rigs (`typical` and `harsh`, the own rig's choice logs from
    /// seed 10000 and the second rig's study logs from seed 70000, 50 each; `cargo run --release
    /// -p pumpwatch-core --example cross_rig`): the worst RMSE of the four was 0.099 for the
    /// windows' estimator alone, 0.084 at 0.25, 0.071 at 0.5 and 0.75, 0.078 for the baseline
    /// alone. Not 0.5: there a `typical` pump tested in cold oil reads far enough off that its
    /// temperature-normalised estimates spread over more than a test's interval (30–70 °C,
    /// `core/tests/oil_temperature.rs`: 0.106 against ±0.104; 0.062 at 0.25), and the own rig's
    /// held-out figures move by more than a tenth; at 0.25 they hold (0.028 → 0.028, 0.061 →
    /// 0.062 on the choice logs).
    pub const PLATEAU_WEIGHT: f64 = 0.25;

    /// The recipe for an estimator reading `signals`.
    ///
    /// With the swash angle: the rig's `harsh` spread with offsets widened to
    /// [`NoiseConfig::wide_offsets`]. On the seed-40000 rig logs it reads `harsh` pumps with an
    /// RMSE of 0.057 where the `typical` set gives 0.076, and `typical` ones as well (0.029);
    /// its interval covers 92 % of `harsh` tests where the `typical` set's covers 61 %.
    ///
    /// With it, too, 3000 samples of the nominal pump (the thesis's training set) for the
    /// nominal branch: a pump that is its type's model then reads with the thesis's accuracy
    /// (0.005 on the rig's `none` logs from seed 10000, where the nuisance-trained estimator
    /// alone reads +0.04 high), and no `typical` or `harsh` log of those took the branch.
    ///
    /// Pressures only: the `typical` spread with MODEL.md's noise, and no nominal branch (the
    /// thesis's pressures-only estimator reads the nominal pump no better, 0.050 against
    /// 0.040). The `harsh` set reads `typical` pumps worse there (0.118 against 0.079), as two
    /// pressures carry too little to average a wider nuisance out.
    pub fn recommended(signals: &[Signal]) -> Self {
        if signals.contains(&Signal::Phi) {
            Self {
                nuisance: Mismatch::Harsh,
                noise: NoiseConfig::wide_offsets(),
                local: LocalConfig::default(),
                nominal_samples: 3000,
                plateau_weight: Some(Self::PLATEAU_WEIGHT),
            }
        } else {
            Self {
                nuisance: Mismatch::Typical,
                noise: NoiseConfig::default(),
                local: LocalConfig::default(),
                nominal_samples: 0,
                plateau_weight: None,
            }
        }
    }

    /// The training set's nuisance ranges.
    pub fn nuisance_ranges(&self) -> NuisanceRanges {
        NuisanceRanges::of(self.nuisance)
    }

    /// The training set: `samples` with the nuisance draws, and the nominal pump's.
    pub fn dataset(&self, samples: usize, seed: u64) -> DatasetConfig {
        DatasetConfig {
            samples,
            seed,
            nuisance: Some(self.nuisance_ranges()),
            nominal_samples: self.nominal_samples,
            ..DatasetConfig::default()
        }
    }

    /// The training config on that set.
    pub fn train_config(&self) -> super::TrainConfig {
        super::TrainConfig {
            noise: Some(self.noise),
            local: Some(self.local),
            plateau_weight: self.plateau_weight,
            ..super::TrainConfig::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_swash_angle_decides_the_spread() {
        assert_eq!(Recipe::recommended(&Signal::ALL).nuisance, Mismatch::Harsh);
        assert_eq!(
            Recipe::recommended(&[Signal::Ps, Signal::Pcp]).nuisance,
            Mismatch::Typical
        );
    }

    #[test]
    fn wide_offsets_widen_only_the_offsets() {
        let (wide, plain) = (NoiseConfig::wide_offsets(), NoiseConfig::default());
        assert!(wide.bias_half_width.ps > plain.bias_half_width.ps);
        assert!(wide.bias_half_width.phi > plain.bias_half_width.phi);
        assert_eq!(wide.gain_sigma, plain.gain_sigma);
        assert_eq!(wide.noise_sigma, plain.noise_sigma);
    }
}
