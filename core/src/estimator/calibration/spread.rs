//! The interval that follows how far a pump type's pumps are from its model (issue 13, "Honest
//! intervals"; `docs/assessment.md`, "Intervals").
//!
//! One test cannot say how far its pump is from its type's parameter set: within a level of the
//! virtual rig nothing a test shows predicts its error, so one width must cover a type whose
//! pumps may be as far off as a `harsh` rig's, and over-covers a careful one. A type's fleet can
//! say it. The model fit's prior distance of its fitted nuisance parameters
//! ([`ModelFitConfig::prior_distance`]) follows the pump — median 2.6 over the rig's `typical`
//! pumps against 13 over its `harsh` ones, their single tests overlapping — and the median over
//! a fleet of pumps tells the two apart.
//!
//! A [`SpreadCalibration`] holds, for a family of spreads ([`SpreadFamily`]: by default from
//! the model through the rig's `typical` and `harsh` spreads, a point's position along it
//! [`SpreadPoint::scale`]), the median distance of simulated rig tests at that spread and the
//! split-conformal half-width of their errors. A test's interval is the half-width at its type's
//! fleet median ([`FleetSpread`]), interpolated between the points and held at the ends: the
//! interval of a pump drawn from a type as spread as this fleet. It needs no labelled log of the
//! type; a calibration on labelled logs ([`super::LogCalibration`]) is the type's own and goes
//! first. Building one simulates tests ([`crate::trial::calibrate_spread`], feature `solver`).

use crate::dataset::DatasetConfig;
use crate::estimator::model_fit::ModelFitConfig;
use crate::rig::{Mismatch, SpreadFamily};
use serde::{Deserialize, Serialize};

/// One spread of the family: what simulated tests of pumps drawn from it gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpreadPoint {
    /// The position along the family ([`SpreadFamily::at`]; the mean of the positions pooled
    /// into this point when their tests could not tell them apart), –.
    pub scale: f64,
    /// Median of the tests' prior distances, –.
    pub median_distance: f64,
    /// Split-conformal half-width of the tests' errors at the calibration's level, –.
    pub half_width: f64,
    /// Tests behind the point (those that gave an estimate and a distance).
    pub tests: usize,
}

/// Half-widths of a test's interval by how far its type's pumps are from the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpreadCalibration {
    /// Nominal coverage of the half-widths, 0–1.
    pub level: f64,
    /// The family, by increasing median distance.
    pub points: Vec<SpreadPoint>,
    /// Fewest pumps of a type whose distances make a fleet median; below, a test takes the
    /// estimator's own interval.
    pub min_pumps: usize,
    /// Steps of a test fitted for its distance (the first usable ones).
    pub steps_fitted: usize,
    /// The pump, step test and grid the fit simulates (its draws unused).
    pub setup: DatasetConfig,
    /// The fit whose prior distance places a test.
    pub fit: ModelFitConfig,
    /// Where the points come from, for a person.
    pub description: String,
    /// The spreads the points lie along; none in a calibration made before the family was
    /// recorded, which lies along the `harsh` spread scaled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<SpreadFamily>,
}

/// How far a type's pumps are from its model, from their tests' distances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FleetSpread {
    /// Pumps with a distance.
    pub pumps: usize,
    /// Median of their distances, –.
    pub median_distance: f64,
}

/// A test's interval from its type's fleet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FleetInterval {
    /// Half-width, –.
    pub half_width: f64,
    /// Nominal coverage, 0–1.
    pub level: f64,
    /// The fleet it was read at.
    pub fleet: FleetSpread,
}

/// A spread calibration that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SpreadError {
    /// Fewer than two points.
    #[error("a spread calibration needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    /// A point's numbers are unusable.
    #[error("spread point {index} (scale {scale}): {reason}")]
    Point {
        /// Its position.
        index: usize,
        /// Its scale.
        scale: f64,
        /// What is wrong.
        reason: String,
    },
    /// The level is not in (0, 1).
    #[error("the spread calibration's level is {0}; a coverage level lies in (0, 1)")]
    Level(f64),
    /// A count is zero.
    #[error("the spread calibration's `{0}` must be at least 1")]
    Zero(&'static str),
}

impl SpreadCalibration {
    /// The spreads the points lie along.
    pub fn family(&self) -> SpreadFamily {
        self.family
            .clone()
            .unwrap_or_else(|| SpreadFamily::scaled(Mismatch::Harsh.spec()))
    }

    /// Each point's spread as a person reads it ([`SpreadFamily::label`]).
    pub fn point_labels(&self) -> Vec<String> {
        let family = self.family();
        self.points.iter().map(|p| family.label(p.scale)).collect()
    }

    /// Everything usable: a level in (0, 1), at least two points with finite, non-negative
    /// numbers and strictly increasing median distances, counts of at least 1.
    pub fn validate(&self) -> Result<(), SpreadError> {
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(SpreadError::Level(self.level));
        }
        if self.points.len() < 2 {
            return Err(SpreadError::TooFewPoints(self.points.len()));
        }
        if self.min_pumps == 0 {
            return Err(SpreadError::Zero("min_pumps"));
        }
        if self.steps_fitted == 0 {
            return Err(SpreadError::Zero("steps_fitted"));
        }
        let mut previous = f64::NEG_INFINITY;
        for (index, p) in self.points.iter().enumerate() {
            let bad = |reason: String| SpreadError::Point {
                index,
                scale: p.scale,
                reason,
            };
            if !(p.half_width.is_finite() && p.half_width >= 0.0) {
                return Err(bad(format!(
                    "half-width {} is not finite and ≥ 0",
                    p.half_width
                )));
            }
            if !(p.median_distance.is_finite() && p.median_distance >= 0.0) {
                return Err(bad(format!(
                    "median distance {} is not finite and ≥ 0",
                    p.median_distance
                )));
            }
            if p.median_distance <= previous {
                return Err(bad(format!(
                    "median distance {} does not exceed the previous point's {previous}: the \
                     family must move away from the model",
                    p.median_distance
                )));
            }
            if p.tests == 0 {
                return Err(bad("rests on no test".into()));
            }
            previous = p.median_distance;
        }
        Ok(())
    }

    /// The half-width for a fleet whose median distance is `median_distance`: linear between
    /// the points, held at the first and last, –.
    pub fn half_width_at(&self, median_distance: f64) -> f64 {
        let (first, last) = match (self.points.first(), self.points.last()) {
            (Some(f), Some(l)) => (f, l),
            _ => return f64::NAN,
        };
        if median_distance <= first.median_distance {
            return first.half_width;
        }
        for pair in self.points.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            if median_distance <= b.median_distance {
                let t =
                    (median_distance - a.median_distance) / (b.median_distance - a.median_distance);
                return a.half_width + t * (b.half_width - a.half_width);
            }
        }
        last.half_width
    }

    /// The interval for a test of `fleet`'s type; `None` while it has fewer than
    /// [`Self::min_pumps`] pumps.
    pub fn interval(&self, fleet: &FleetSpread) -> Option<FleetInterval> {
        (fleet.pumps >= self.min_pumps && fleet.median_distance.is_finite()).then(|| {
            FleetInterval {
                half_width: self.half_width_at(fleet.median_distance),
                level: self.level,
                fleet: *fleet,
            }
        })
    }

    /// The narrowest and widest half-widths it can give, –.
    pub fn half_width_range(&self) -> (f64, f64) {
        self.points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.half_width), hi.max(p.half_width))
            })
    }
}

impl FleetSpread {
    /// From one distance per pump (non-finite ones ignored); `None` without any.
    pub fn of(distances: &[f64]) -> Option<Self> {
        let mut d: Vec<f64> = distances
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        let n = d.len();
        let median = if n % 2 == 1 {
            d[n / 2]
        } else {
            0.5 * (d[n / 2 - 1] + d[n / 2])
        };
        Some(Self {
            pumps: n,
            median_distance: median,
        })
    }
}

#[cfg(feature = "solver")]
mod fitting {
    use super::SpreadCalibration;
    use crate::estimator::Estimator;
    use crate::estimator::StepWindow;
    use crate::estimator::model_fit::{FitError, ModelFitEstimator};

    impl SpreadCalibration {
        /// The fit that measures a test's distance, started from `estimator`'s estimates.
        pub fn fit_for(&self, estimator: &Estimator) -> Result<ModelFitEstimator, FitError> {
            let inner = Estimator {
                spread_calibration: None,
                ..estimator.clone()
            };
            ModelFitEstimator::new(inner, self.setup.clone(), self.fit.clone())
        }

        /// A test's prior distance: the mean over its first [`Self::steps_fitted`] usable steps
        /// of each fit's [`crate::estimator::model_fit::ModelFitConfig::prior_distance`]; `None`
        /// when no step could be fitted.
        pub fn test_distance(
            &self,
            fit: &ModelFitEstimator,
            windows: &[StepWindow],
        ) -> Option<f64> {
            let distances: Vec<f64> = windows
                .iter()
                .take(self.steps_fitted)
                .filter_map(|w| fit.fit(&w.sample).ok())
                .map(|r| self.fit.prior_distance(&r.values))
                .filter(|d| d.is_finite())
                .collect();
            (!distances.is_empty()).then(|| distances.iter().sum::<f64>() / distances.len() as f64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calibration(points: &[(f64, f64)]) -> SpreadCalibration {
        SpreadCalibration {
            level: 0.9,
            points: points
                .iter()
                .enumerate()
                .map(|(i, &(d, h))| SpreadPoint {
                    scale: 0.25 * (i + 1) as f64,
                    median_distance: d,
                    half_width: h,
                    tests: 100,
                })
                .collect(),
            min_pumps: 20,
            steps_fitted: 2,
            setup: DatasetConfig::default(),
            fit: ModelFitConfig::default(),
            description: "test".into(),
            family: None,
        }
    }

    #[test]
    fn the_half_width_is_interpolated_and_held_at_the_ends() {
        let c = calibration(&[(1.0, 0.05), (5.0, 0.09), (13.0, 0.11)]);
        c.validate().unwrap();
        assert_eq!(c.half_width_at(0.2), 0.05);
        assert!((c.half_width_at(3.0) - 0.07).abs() < 1e-12);
        assert!((c.half_width_at(9.0) - 0.10).abs() < 1e-12);
        assert_eq!(c.half_width_at(40.0), 0.11);
        assert_eq!(c.half_width_range(), (0.05, 0.11));
    }

    #[test]
    fn a_small_fleet_takes_no_fleet_interval() {
        let c = calibration(&[(1.0, 0.05), (5.0, 0.09)]);
        let distances: Vec<f64> = (0..19).map(f64::from).collect();
        let fleet = FleetSpread::of(&distances).unwrap();
        assert_eq!((fleet.pumps, fleet.median_distance), (19, 9.0));
        assert_eq!(c.interval(&fleet), None);
        let fleet = FleetSpread::of(&[distances, vec![f64::NAN, 1.0]].concat()).unwrap();
        assert_eq!((fleet.pumps, fleet.median_distance), (20, 8.5));
        let i = c.interval(&fleet).unwrap();
        assert_eq!((i.half_width, i.level, i.fleet.pumps), (0.09, 0.9, 20));
        assert_eq!(FleetSpread::of(&[f64::NAN]), None);
    }

    #[test]
    fn unusable_calibrations_say_what_is_wrong() {
        let e = calibration(&[(1.0, 0.05)]).validate().unwrap_err();
        assert_eq!(e, SpreadError::TooFewPoints(1));
        let e = calibration(&[(5.0, 0.05), (4.0, 0.09)])
            .validate()
            .unwrap_err();
        assert!(e.to_string().contains("spread point 1") && e.to_string().contains("previous"));
        let e = calibration(&[(1.0, f64::NAN), (4.0, 0.09)])
            .validate()
            .unwrap_err();
        assert!(e.to_string().contains("half-width NaN"), "{e}");
        let mut c = calibration(&[(1.0, 0.05), (4.0, 0.09)]);
        c.level = 1.0;
        assert_eq!(c.validate().unwrap_err(), SpreadError::Level(1.0));
        c.level = 0.9;
        c.min_pumps = 0;
        assert_eq!(c.validate().unwrap_err(), SpreadError::Zero("min_pumps"));
    }
}
