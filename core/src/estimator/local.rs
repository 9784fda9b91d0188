//! Local experts: the thesis's estimator trained again on the samples whose leakage lies near
//! each of a few levels, and blended by where the global estimate falls.
//!
//! One linear map over the whole factor box (Y_rslope 0.01–1.99) has to be a compromise: how a
//! step's transient moves with leakage bends over that range, and with the nuisance parameters
//! of a real pump drawn into the training set ([`crate::dataset::NuisanceRanges`]) the bend is
//! what is left in the cross-validated error. Each expert sees a band of ±`half_width` around its
//! centre, so its map follows the local slope; the global estimate only chooses the pair of
//! experts whose centres bracket it, and the answer is their linear blend (continuous in the
//! estimate, so a step near a centre does not jump).
//!
//! The interval of the blend is the blend of the experts' cross-validated half-widths: narrower
//! where the estimate is better (small leakage), wider where it is not.

use super::{Estimator, EstimatorError, GridSample, PredictError, Prediction, TrainConfig};
use crate::dataset::{Dataset, Progress};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// How many experts, over which bands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalConfig {
    /// Experts, their centres spread evenly over the training set's target range.
    pub experts: usize,
    /// Half-width of each expert's band of the target, target units.
    pub half_width: f64,
    /// Largest k each expert's cross-validation tries (a band needs fewer components than the
    /// whole box: on 3000 nuisance samples the experts chose 9 to 21 of 40).
    pub max_pcs: usize,
}

impl Default for LocalConfig {
    /// Eight experts of ±0.3 over Table 4.2's 0.01–1.99 (bands overlap by half).
    fn default() -> Self {
        Self {
            experts: 8,
            half_width: 0.3,
            max_pcs: 40,
        }
    }
}

/// One expert: the estimator trained on the samples of its band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalExpert {
    /// Centre of its band, target units.
    pub centre: f64,
    /// The band it was trained on, target units.
    pub band: (f64, f64),
    /// Its estimator (itself without experts).
    pub estimator: Estimator,
}

impl LocalConfig {
    pub(super) fn validate(&self) -> Result<(), EstimatorError> {
        let bad = |field, reason: String| Err(EstimatorError::InvalidConfig { field, reason });
        if !(2..=50).contains(&self.experts) {
            return bad(
                "local.experts",
                format!("must be between 2 and 50 (got {})", self.experts),
            );
        }
        if self.max_pcs == 0 {
            return bad("local.max_pcs", "must be at least 1".into());
        }
        if !(self.half_width.is_finite() && self.half_width > 0.0) {
            return bad(
                "local.half_width",
                format!("must be a positive width (got {})", self.half_width),
            );
        }
        Ok(())
    }
}

/// Train the experts of `local` on `ds` with `config`'s other settings; `progress` counts
/// experts done.
pub(super) fn train_experts(
    ds: &Dataset,
    config: &TrainConfig,
    local: &LocalConfig,
    target_range: (f64, f64),
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<LocalExpert>, EstimatorError> {
    let (lo, hi) = target_range;
    let inner = TrainConfig {
        local: None,
        plateau_weight: None,
        max_pcs: local.max_pcs,
        ..config.clone()
    };
    let done = AtomicUsize::new(0);
    // Each expert's training is independent of the others' (its band, its own folds), so they
    // run side by side; the result is the same in any order.
    super::pca::in_parallel(local.experts, |i| {
        let centre = lo + (hi - lo) * (i as f64 + 0.5) / local.experts as f64;
        let band = (centre - local.half_width, centre + local.half_width);
        let part = ds.select(|f| (band.0..=band.1).contains(&config.target.of(f)));
        let estimator = super::train(&part, &inner, &|_| {}, cancel).map_err(|e| match e {
            EstimatorError::TooFewSamples { needed, got, .. } => EstimatorError::InvalidConfig {
                field: "local",
                reason: format!(
                    "the expert at {centre:.3} has {got} samples in its band {:.3}–{:.3}, fewer than the {needed} its cross-validation needs: use more samples, fewer experts or wider bands",
                    band.0, band.1
                ),
            },
            other => other,
        })?;
        progress(Progress {
            done: done.fetch_add(1, Ordering::Relaxed) + 1,
            total: local.experts,
        });
        Ok(LocalExpert {
            centre,
            band,
            estimator,
        })
    })
    .into_iter()
    .collect()
}

/// The two of the increasing `centres` that bracket `value` and the weight of the second
/// (0 … 1; past the outer centres, the outer one alone).
fn bracket(centres: impl Iterator<Item = f64> + Clone, value: f64) -> Option<(usize, usize, f64)> {
    let last = centres.clone().count().checked_sub(1)?;
    let upper = centres.clone().position(|c| c > value);
    Some(match upper {
        Some(0) => (0, 0, 0.0),
        None => (last, last, 0.0),
        Some(j) => {
            let a = centres.clone().nth(j - 1)?;
            let b = centres.clone().nth(j)?;
            (j - 1, j, (value - a) / (b - a))
        }
    })
}

fn centres(experts: &[LocalExpert]) -> impl Iterator<Item = f64> + Clone + '_ {
    experts.iter().map(|e| e.centre)
}

/// The blend of the experts bracketing the global estimate `global` of `sample`.
pub(super) fn predict(
    experts: &[LocalExpert],
    global: &Prediction,
    sample: &GridSample,
) -> Result<Prediction, PredictError> {
    let Some((i, j, w)) = bracket(centres(experts), global.value) else {
        return Ok(*global);
    };
    let a = experts[i].estimator.predict(sample)?;
    let b = if j == i {
        a
    } else {
        experts[j].estimator.predict(sample)?
    };
    let value = (1.0 - w) * a.value + w * b.value;
    let half = (1.0 - w) * (a.upper - a.value) + w * (b.upper - b.value);
    Ok(Prediction {
        value,
        lower: value - half,
        upper: value + half,
        level: global.level,
        nominal_model: false,
    })
}

/// The blended cross-validated half-width at `value`.
pub(super) fn half_width_at(experts: &[LocalExpert], value: f64) -> Option<f64> {
    let (i, j, w) = bracket(centres(experts), value)?;
    Some(
        (1.0 - w) * experts[i].estimator.interval_half_width
            + w * experts[j].estimator.interval_half_width,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bracket_blends_between_centres_and_holds_the_ends() {
        let c = [0.25, 0.75, 1.25];
        let b = |v| bracket(c.iter().copied(), v);
        assert_eq!(b(0.1), Some((0, 0, 0.0)));
        assert_eq!(b(2.0), Some((2, 2, 0.0)));
        let (i, j, w) = b(0.5).unwrap();
        assert_eq!((i, j), (0, 1));
        assert!((w - 0.5).abs() < 1e-12);
        let (i, j, w) = b(1.0).unwrap();
        assert_eq!((i, j), (1, 2));
        assert!((w - 0.5).abs() < 1e-12);
        assert_eq!(bracket(std::iter::empty(), 1.0), None);
    }
}
