//! The nominal-model branch: a step whose windows the pump type's own model explains, to within
//! the noise, is read by the thesis's estimator; every other step by the estimator trained
//! through what real pumps vary.
//!
//! Why two: an estimator trained with nuisance draws ([`crate::dataset::NuisanceRanges`]) has
//! to average over parameters a step cannot tell from leakage (the margin after the step above
//! all), so it reads a pump that has none of that spread with its prior's bias (on the rig's
//! `none` logs +0.04 where the thesis's estimator errs by 0.006). Whether a pump is its type's
//! model shows plainly: the model's own variations (leakage, bulk moduli) span a subspace of
//! the feature rows that leaves a nominal pump's step nothing outside it but noise, while a
//! `typical` rig pump leaves about a hundred times more and a `harsh` one five hundred (per step
//! on the rig logs from seed 10000, 20 per level, in standardised units: `none` 0.0015–0.0018,
//! `typical` from 0.025 with a median of 0.15, `harsh` from 0.19 with a median of 0.72).
//!
//! The residual is the mean square, per feature, of the standardised row (standardised as the
//! branch's estimator does) outside the leading [`COMPONENTS`] principal directions of the
//! branch's noise-free samples. Its floor is the step's own noise: the variance of each signal
//! over the window's steady part before the step, in the same standardised units — what a
//! step of the nominal pump leaves outside the subspace is at most that (white noise leaves
//! it all but the few directions' share, filtered noise less). A recorded step also carries
//! what no simulated window does — the analysis's filtering and resampling, the ripple's
//! remnant, the shaft speed's wander — which on the rig's `none` logs leaves 0.0015–0.0018
//! where the steady part's noise alone would give 0.0003: that is [`ALLOWANCE`]'s share. A
//! step is the nominal pump's when its residual is within [`THRESHOLD_OVER_FLOOR`] times its
//! floor plus the allowance.

use super::pca::{Domain, NoiseConfig, TrainConfig, design_matrix};
use super::{ArtifactError, Estimator, EstimatorError};
use crate::dataset::{Dataset, Progress};
use crate::pca::Pca;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// Principal directions of the nominal pump's steps the residual is taken outside of: the
/// model's four factors bend the transient, so a few more than four (on the rig's `none` logs
/// the residual falls to its noise floor by 16).
pub const COMPONENTS: usize = 32;

/// The largest residual over its noise floor of a nominal step: white noise gives about 1, the
/// filtered noise of a rig log less.
pub const THRESHOLD_OVER_FLOOR: f64 = 3.0;

/// What a recorded nominal step leaves outside the subspace besides its noise, standardised
/// units²: three times the most of the rig's `none` logs (0.0018; seeds 10000–10019, 80
/// steps), a fifth of the least of its `typical` ones (0.025).
pub const ALLOWANCE: f64 = 5e-3;

/// The share of the window before the step whose signals are taken as steady (the rest of it
/// may already hold the onset).
const STEADY_SHARE: f64 = 0.8;

/// The thesis's estimator and the test that says when it applies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalBranch {
    /// The thesis's estimator, trained on the nominal pump's samples with MODEL.md's noise
    /// augmentation; its signals, grid and domain are the main estimator's.
    pub estimator: Estimator,
    /// Mean of the noise-free nominal rows, standardised by `estimator`'s standardiser.
    pub centre: Vec<f64>,
    /// The leading principal directions of those rows: [`COMPONENTS`] directions of
    /// `centre.len()` values each, direction-major, orthonormal.
    pub directions: Vec<f64>,
    /// Largest ratio of a step's residual to its noise floor for the step to be read by this
    /// branch ([`THRESHOLD_OVER_FLOOR`]), besides `allowance`.
    pub threshold_over_floor: f64,
    /// Residual allowed besides the noise, standardised units² ([`ALLOWANCE`]).
    pub allowance: f64,
}

impl NominalBranch {
    /// Train the branch on the nominal pump's samples (`ds` without nuisance ranges, e.g. the
    /// second part of [`Dataset::split_nominal`]) for a main estimator trained with `main`.
    pub fn train(
        ds: &Dataset,
        main: &TrainConfig,
        progress: &(dyn Fn(Progress) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Self, EstimatorError> {
        if main.domain != Domain::Time {
            return Err(EstimatorError::InvalidConfig {
                field: "domain",
                reason: "the nominal branch reads time-domain rows".into(),
            });
        }
        if ds.config.nuisance.is_some() {
            return Err(EstimatorError::InvalidConfig {
                field: "nominal_samples",
                reason: "the nominal branch trains on the nominal pump's samples only".into(),
            });
        }
        let noise = NoiseConfig {
            seed: main.noise.map_or(NoiseConfig::default().seed, |n| n.seed),
            ..NoiseConfig::default()
        };
        let config = TrainConfig {
            noise: Some(noise),
            local: None,
            plateau_weight: None,
            ..main.clone()
        };
        let estimator = super::train(ds, &config, progress, cancel)?;
        let p = estimator.n_features();
        let standardise = |x: faer::Mat<f64>| {
            faer::Mat::from_fn(x.nrows(), p, |i, j| {
                estimator.standardiser.apply(j, x[(i, j)])
            })
        };
        let clean = standardise(
            design_matrix(
                ds,
                &TrainConfig {
                    noise: None,
                    ..config.clone()
                },
            )
            .0,
        );
        let n = clean.nrows();
        let centre: Vec<f64> = (0..p)
            .map(|j| (0..n).map(|i| clean[(i, j)]).sum::<f64>() / n as f64)
            .collect();
        let centred = faer::Mat::from_fn(n, p, |i, j| clean[(i, j)] - centre[j]);
        let components = COMPONENTS.min(n.saturating_sub(1)).min(p);
        let pca = Pca::fit_leading(centred.as_ref(), components, config.seed)?;
        let mut directions = Vec::with_capacity(components * p);
        for c in 0..components.min(pca.directions.ncols()) {
            directions.extend((0..p).map(|j| pca.directions[(j, c)]));
        }
        Ok(Self {
            estimator,
            centre,
            directions,
            threshold_over_floor: THRESHOLD_OVER_FLOOR,
            allowance: ALLOWANCE,
        })
    }

    /// Mean square per feature of the standardised `row` outside the nominal steps' subspace.
    pub fn residual(&self, row: &[f64]) -> f64 {
        let p = self.centre.len();
        let z: Vec<f64> = row
            .iter()
            .zip(&self.centre)
            .enumerate()
            .map(|(j, (v, c))| self.estimator.standardiser.apply(j, *v) - c)
            .collect();
        let total: f64 = z.iter().map(|v| v * v).sum();
        let inside: f64 = self
            .directions
            .chunks_exact(p)
            .map(|d| d.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>().powi(2))
            .sum();
        ((total - inside) / p as f64).max(0.0)
    }

    /// The step's noise in the residual's units: the variance of each signal of the time-domain
    /// `row` over the steady part of the window before the step, over the feature's scale²,
    /// averaged over the features.
    pub fn noise_floor(&self, row: &[f64]) -> f64 {
        let grid = self.estimator.grid;
        let m = grid.len();
        let steady = grid
            .times_s()
            .iter()
            .take_while(|t| **t < STEADY_SHARE * grid.t_step_s)
            .count();
        if steady < 2 || m == 0 {
            return f64::NAN;
        }
        let scale = &self.estimator.standardiser.scale;
        let mut sum = 0.0;
        for (s, signal) in row.chunks_exact(m).enumerate() {
            let part = &signal[..steady];
            let mean = part.iter().sum::<f64>() / steady as f64;
            let var = part.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (steady - 1) as f64;
            sum += scale[s * m..(s + 1) * m]
                .iter()
                .map(|k| var / (k * k))
                .sum::<f64>();
        }
        sum / row.len() as f64
    }

    /// Whether a step with time-domain feature `row` is the nominal pump's, to within its noise.
    pub fn fits(&self, row: &[f64]) -> bool {
        // A noise-free step (a simulation) has a floor of 0 and fits only exactly.
        self.residual(row) <= self.threshold_over_floor * self.noise_floor(row) + self.allowance
    }

    /// The checks on loading: sizes that fit the main estimator's rows, orthonormal-sized
    /// directions, a threshold and allowance ≥ 0.
    pub(super) fn check(&self, n_features: usize) -> Result<(), ArtifactError> {
        let bad = |field, reason: String| Err(ArtifactError::Inconsistent { field, reason });
        self.estimator.check()?;
        if self.estimator.n_features() != n_features || self.centre.len() != n_features {
            return bad(
                "nominal.centre",
                format!(
                    "has {} values and its estimator takes {}; the main estimator's rows have {n_features}",
                    self.centre.len(),
                    self.estimator.n_features()
                ),
            );
        }
        if self.directions.is_empty() || !self.directions.len().is_multiple_of(n_features) {
            return bad(
                "nominal.directions",
                format!(
                    "holds {} values, not a whole number of directions of {n_features}",
                    self.directions.len()
                ),
            );
        }
        if self
            .centre
            .iter()
            .chain(&self.directions)
            .any(|v| !v.is_finite())
        {
            return bad("nominal.directions", "must be finite numbers".into());
        }
        if self.estimator.domain != Domain::Time {
            return bad(
                "nominal.estimator.domain",
                "must be time: the branch reads the steady part before the step".into(),
            );
        }
        for (field, v) in [
            ("nominal.threshold_over_floor", self.threshold_over_floor),
            ("nominal.allowance", self.allowance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, format!("must be a number ≥ 0 (got {v})"));
            }
        }
        Ok(())
    }
}

#[cfg(all(test, feature = "solver"))]
mod tests {
    use super::*;
    use crate::dataset::{DatasetConfig, NuisanceRanges, generate};
    use crate::estimator::{GridSample, PerSignal, design_matrix, train};
    use crate::grid::Signal;
    use crate::rig::Mismatch;
    use rand::SeedableRng;

    fn make(samples: usize, nominal_samples: usize, seed: u64) -> Dataset {
        generate(
            &DatasetConfig {
                samples,
                nominal_samples,
                seed,
                nuisance: Some(NuisanceRanges::of(Mismatch::Typical)),
                ..DatasetConfig::default()
            },
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap()
    }

    /// White noise of the rig's raw size (0.02 MPa, 0.02°), no gain or offset.
    fn white() -> NoiseConfig {
        NoiseConfig {
            gain_sigma: PerSignal::all(0.0),
            bias_half_width: PerSignal::all(0.0),
            noise_sigma: PerSignal {
                ps: 0.02e6,
                pcp: 0.02e6,
                phi: 0.02f64.to_radians(),
            },
            seed: 5,
        }
    }

    fn noisy_sample(ds: &Dataset, i: usize) -> GridSample {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(i as u64);
        let mut get = |s| {
            let mut v = ds.signal(i, s).to_vec();
            white().apply(s, &mut v, &mut rng);
            Some(v)
        };
        GridSample {
            grid: ds.config.grid,
            ps_pa: get(Signal::Ps),
            pcp_pa: get(Signal::Pcp),
            phi_rad: get(Signal::Phi),
        }
    }

    #[test]
    fn the_nominal_pump_fits_and_a_pump_with_typical_deviations_does_not() {
        let (_, nominal) = make(1, 400, 1).split_nominal();
        let branch = NominalBranch::train(
            &nominal,
            &TrainConfig::default(),
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        let ratios = |ds: &Dataset| {
            let (x, _) = design_matrix(
                ds,
                &TrainConfig {
                    noise: Some(white()),
                    ..TrainConfig::default()
                },
            );
            (0..x.nrows())
                .map(|i| {
                    let row: Vec<f64> = (0..x.ncols()).map(|j| x[(i, j)]).collect();
                    assert_eq!(
                        branch.fits(&row),
                        branch.residual(&row)
                            <= THRESHOLD_OVER_FLOOR * branch.noise_floor(&row) + ALLOWANCE
                    );
                    (
                        branch.residual(&row) / branch.noise_floor(&row),
                        branch.fits(&row),
                    )
                })
                .collect::<Vec<_>>()
        };
        // Other draws of the nominal pump: white noise leaves about its own variance outside.
        let (drawn, others) = make(30, 30, 2).split_nominal();
        let (nominal, fit): (Vec<f64>, Vec<bool>) = ratios(&others).into_iter().unzip();
        assert!(fit.iter().all(|f| *f));
        assert!(
            nominal
                .iter()
                .all(|r| (0.5..THRESHOLD_OVER_FLOOR).contains(r)),
            "nominal steps' residual over floor {nominal:.2?}"
        );
        // The same factors with the typical spread of lumped constants, orifices and margin: one
        // step alone, without the rig's transducer errors, may hide a small deviation in the
        // noise (of 30 here, one lies at 2.4), most stand far out.
        let (mut typical, fit): (Vec<f64>, Vec<bool>) = ratios(&drawn).into_iter().unzip();
        assert!(fit.iter().filter(|f| **f).count() <= 2, "{fit:?}");
        typical.sort_by(f64::total_cmp);
        assert!(
            typical[2] > THRESHOLD_OVER_FLOOR && typical[15] > 10.0 * THRESHOLD_OVER_FLOOR,
            "typical steps' residual over floor {typical:.2?}"
        );
    }

    #[test]
    fn a_set_with_nominal_samples_trains_the_branch_and_reads_its_steps_by_it() {
        let ds = make(120, 120, 3);
        let est = train(
            &ds,
            &TrainConfig::default(),
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        let branch = est.nominal.as_deref().expect("a branch");
        assert_eq!(
            est.cv.samples, 120,
            "the main estimator trains on the drawn part"
        );
        assert_eq!(branch.estimator.cv.samples, 120);
        let back = Estimator::from_json(&est.to_json()).unwrap();
        assert_eq!(back, est);

        let (drawn, nominal) = ds.split_nominal();
        let p = est.predict(&noisy_sample(&nominal, 0)).unwrap();
        assert!(p.nominal_model);
        assert_eq!(
            p.value,
            branch
                .estimator
                .predict(&noisy_sample(&nominal, 0))
                .unwrap()
                .value
        );
        let q = est.predict(&noisy_sample(&drawn, 0)).unwrap();
        assert!(!q.nominal_model);
        // A test of nominal steps takes the branch's interval, others the estimator's own.
        use crate::estimator::StepEstimator;
        assert_eq!(
            est.test_interval(&[p, p, q], 1.0).0,
            branch.estimator.test_interval(&[], 1.0).0
        );
        assert_eq!(
            est.test_interval(&[p, q, q], 1.0).0,
            Estimator {
                nominal: None,
                ..est.clone()
            }
            .test_interval(&[], 1.0)
            .0
        );

        let mut damaged = est.clone();
        damaged.nominal.as_mut().unwrap().allowance = -1.0;
        damaged.content_hash = damaged.compute_hash();
        assert!(
            Estimator::from_json(&damaged.to_json())
                .unwrap_err()
                .to_string()
                .contains("nominal.allowance")
        );
    }
}
