//! The plateau baseline: a step's leakage read from its two steady levels alone, through the
//! nominal pump's steady flow balance — no transient, no training on the window's shape.
//!
//! At a steady state the pump delivers the load-sense (load) flow, the case drain and the
//! control leakages: `f_gain·φ = Q_ls + R_slope·P_s + y_int + Q_cp`. The load flow is set by the
//! margin across the load-sense orifice, the same before and after a step, so across the step
//!
//! ```text
//! f_gain·(φ_after − φ_before) = R_slope·(P_after − P_before) + Δ(the rest)
//! ```
//!
//! and `R_slope = (f_gain·Δφ − f_gain·Δφ₀)/ΔP`, where Δφ₀ is the swash-angle change of the
//! nominal pump with no leakage at all (the control leakage and regulation terms, from the
//! model's steady states). `y_int` cancels; so do offsets of the swash and pressure
//! transducers. What is left to err: the gain of the swash transducer, the pump's own
//! `f_gain`, and a margin that differs after the step from before (Appendix C.5).
//!
//! It is the estimator to beat: [`crate::trial`] scores it beside the PCA estimator.

use crate::estimator::{GridSample, PredictError, Prediction};
use crate::grid::{Grid, Signal};
use crate::model::PumpModel;
use crate::params::{PumpParams, R_SLOPE_MEDIAN_M3_S_PA};
use crate::scenario::StepTest;
use crate::steady::{SteadyStateError, steady_state};
use serde::{Deserialize, Serialize};

/// Share of the window before the step onset averaged for the level before (the samples nearest
/// the onset are left out: the step begins there).
const BEFORE_SHARE: f64 = 0.8;
/// Start of the averaged level after the step, fraction of the window after the step (the
/// transient has settled by then over the factor box).
const AFTER_FROM: f64 = 0.7;

/// The plateau baseline for one pump type and step test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateauEstimator {
    /// The window it reads (the PCA estimator's grid, so both see the same samples).
    pub grid: Grid,
    /// The nominal pump's flow per swash angle, m³/(s·rad).
    pub f_gain_m3_s_rad: f64,
    /// Swash-angle change across the step of the nominal pump without leakage, rad.
    pub dphi_no_leak_rad: f64,
    /// Half-width of the interval at `interval_level`, leakage factor (from labelled samples,
    /// see [`PlateauEstimator::with_interval`]; 0 until then).
    pub interval_half_width: f64,
    /// Nominal coverage of the interval, 0–1.
    pub interval_level: f64,
    /// The straight line `a + b·ratio` from the flow-balance ratio to the leakage factor,
    /// fitted on simulated samples ([`PlateauEstimator::calibrated`]); `(0, 1)`: the balance
    /// as it stands.
    #[serde(default = "identity")]
    pub line: (f64, f64),
    /// RMSE of the line on the samples it was fitted on, leakage factor (absent until
    /// [`PlateauEstimator::calibrated`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_rmse: Option<f64>,
    /// Smallest and largest leakage factor of those samples, –: estimates outside it
    /// extrapolate the line (absent until [`PlateauEstimator::calibrated`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_range: Option<(f64, f64)>,
}

fn identity() -> (f64, f64) {
    (0.0, 1.0)
}

/// The baseline blended into another estimator's step estimates (`weight` of it, the rest the
/// other's): a step's windows mislead a map trained on simulated shapes through other pump
/// deviations (the valve's constants, the lags) than they mislead the steady levels (the margin
/// after the step), so the mean errs less than either where the pumps are unlike the training
/// set's (`docs/assessment.md`, "Which estimator for a real pump").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateauBlend {
    /// Share of the baseline in each estimate, in (0, 1].
    pub weight: f64,
    /// The baseline, fitted on the other estimator's training set.
    pub baseline: PlateauEstimator,
}

impl PlateauBlend {
    /// `other` (a step's estimate by the other estimator) with the baseline's estimate of the
    /// same window blended in. The interval keeps the other's width around the blended value
    /// (its cross-validated width); the widths a fleet reads ([`crate::estimator::calibration::spread`]) or
    /// labelled logs give are measured on the blend itself.
    pub fn blend(
        &self,
        other: Prediction,
        sample: &GridSample,
    ) -> Result<Prediction, PredictError> {
        let baseline = self.baseline.predict(sample)?;
        let value = (1.0 - self.weight) * other.value + self.weight * baseline.value;
        Ok(Prediction {
            value,
            lower: value - (other.value - other.lower),
            upper: value + (other.upper - other.value),
            ..other
        })
    }

    /// The checks on loading: a weight in (0, 1] and a usable baseline on the estimator's grid.
    pub fn check(&self, grid: Grid) -> Result<(), String> {
        if !(self.weight > 0.0 && self.weight <= 1.0) {
            return Err(format!("`weight` must be in (0, 1] (got {})", self.weight));
        }
        if self.baseline.grid != grid {
            return Err("the baseline reads another window than the estimator".into());
        }
        self.baseline.check()
    }
}

/// The steady levels a step's window shows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plateaus {
    /// Pump pressure before and after, Pa.
    pub ps_pa: (f64, f64),
    /// Swash angle before and after, rad.
    pub phi_rad: (f64, f64),
}

impl PlateauEstimator {
    /// The baseline for `params` stepping as `test` does, reading windows on `grid`.
    pub fn new(params: &PumpParams, test: &StepTest, grid: Grid) -> Result<Self, SteadyStateError> {
        let mut dry = params.clone();
        dry.r_slope_m3_s_pa = 0.0;
        let before = steady_state(&PumpModel::new(&dry, test.k_load_before_m2))?;
        let after = steady_state(&PumpModel::new(&dry, test.k_load_after_m2))?;
        Ok(Self {
            grid,
            f_gain_m3_s_rad: params.f_gain_m3_s_rad,
            dphi_no_leak_rad: after.phi_rad - before.phi_rad,
            interval_half_width: 0.0,
            interval_level: 0.9,
            line: identity(),
            training_rmse: None,
            target_range: None,
        })
    }

    /// The baseline with its two constants fitted on a training set, as the PCA estimator is:
    /// the line from the flow-balance ratio to the leakage factor by least squares over the
    /// samples (which takes up what the balance leaves out), and the interval from the
    /// split-conformal quantile of the residuals at `level`.
    pub fn calibrated(
        params: &PumpParams,
        ds: &crate::dataset::Dataset,
        level: f64,
    ) -> Result<Self, SteadyStateError> {
        let mut est = Self::new(params, &ds.config.step_test(), ds.config.grid)?;
        let pairs: Vec<(f64, f64)> = (0..ds.len())
            .filter_map(|i| {
                let sample = GridSample::from_dataset(ds, i);
                let ratio = est.predict(&sample).ok()?.value;
                ratio.is_finite().then_some((ratio, ds.factors[i].r_slope))
            })
            .collect();
        let n = pairs.len() as f64;
        if n >= 2.0 {
            let (mx, my) = pairs
                .iter()
                .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
            let sxx: f64 = pairs.iter().map(|(x, _)| (x - mx).powi(2)).sum();
            let sxy: f64 = pairs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
            if sxx > 0.0 {
                let b = sxy / sxx;
                est.line = (my - b * mx, b);
            }
        }
        let (a, b) = est.line;
        let errors: Vec<f64> = pairs.iter().map(|(x, y)| a + b * x - y).collect();
        if !errors.is_empty() {
            est.training_rmse =
                Some((errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt());
            est.target_range = pairs.iter().map(|&(_, y)| y).fold(None, |r, y| match r {
                None => Some((y, y)),
                Some((lo, hi)) => Some((f64::min(lo, y), f64::max(hi, y))),
            });
        }
        Ok(est.with_interval(&errors, level))
    }

    /// The same with the split-conformal half-width of its absolute errors on labelled samples
    /// (`errors` = estimate − truth) at `level`.
    pub fn with_interval(mut self, errors: &[f64], level: f64) -> Self {
        let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
        self.interval_half_width = crate::estimator::conformal_half_width(&mut abs, level);
        self.interval_level = level;
        self
    }

    /// The checks on loading a stored baseline: a usable grid, finite constants, a flow gain
    /// and a line slope that are not zero, a half-width ≥ 0 and a level in (0, 1).
    pub fn check(&self) -> Result<(), String> {
        let g = self.grid;
        if g.points < 3 || !(g.t_step_s >= 0.0 && g.t_end_s > g.t_step_s && g.t_end_s.is_finite()) {
            return Err(format!(
                "grid needs ≥ 3 points and 0 ≤ t_step < t_end (got {g:?})"
            ));
        }
        for (field, v) in [
            ("f_gain_m3_s_rad", self.f_gain_m3_s_rad),
            ("dphi_no_leak_rad", self.dphi_no_leak_rad),
            ("line.0", self.line.0),
            ("line.1", self.line.1),
        ] {
            if !v.is_finite() {
                return Err(format!("`{field}` is {v}, not a finite number"));
            }
        }
        if self.f_gain_m3_s_rad == 0.0 || self.line.1 == 0.0 {
            return Err("`f_gain_m3_s_rad` and the line's slope must not be 0".into());
        }
        if !(self.interval_half_width.is_finite() && self.interval_half_width >= 0.0) {
            return Err(format!(
                "`interval_half_width` must be finite and ≥ 0 (got {})",
                self.interval_half_width
            ));
        }
        if !(self.interval_level > 0.0 && self.interval_level < 1.0) {
            return Err(format!(
                "`interval_level` must be in (0, 1) (got {})",
                self.interval_level
            ));
        }
        Ok(())
    }

    /// The plateaus of a window, or why not.
    pub fn plateaus(&self, sample: &GridSample) -> Result<Plateaus, PredictError> {
        let times = self.grid.times_s();
        let step = self.grid.t_step_s;
        let before_from = step * (1.0 - BEFORE_SHARE);
        let after_from = step + AFTER_FROM * (self.grid.t_end_s - step);
        let mean_where = |v: &[f64], keep: &dyn Fn(f64) -> bool| {
            let (sum, n) = times
                .iter()
                .zip(v)
                .filter(|(t, _)| keep(**t))
                .fold((0.0, 0usize), |(s, n), (_, x)| (s + x, n + 1));
            sum / n.max(1) as f64
        };
        let levels = |s: Signal| -> Result<(f64, f64), PredictError> {
            let v = sample.get(s).ok_or(PredictError::MissingSignal(s))?;
            if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                return Err(PredictError::NonFinite { signal: s, index });
            }
            if v.len() != times.len() {
                return Err(PredictError::LengthMismatch {
                    signal: s,
                    expected: times.len(),
                    got: v.len(),
                });
            }
            Ok((
                mean_where(v, &|t| t >= before_from && t < step),
                mean_where(v, &|t| t >= after_from),
            ))
        };
        Ok(Plateaus {
            ps_pa: levels(Signal::Ps)?,
            phi_rad: levels(Signal::Phi)?,
        })
    }

    /// The leakage factor Y_rslope of one step's window.
    pub fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError> {
        if sample.grid != self.grid {
            return Err(PredictError::GridMismatch {
                expected: self.grid,
                got: sample.grid,
            });
        }
        let p = self.plateaus(sample)?;
        let dp = p.ps_pa.1 - p.ps_pa.0;
        let dphi = p.phi_rad.1 - p.phi_rad.0;
        // A window without a pressure step has no leakage in it: the steps module only passes
        // steps of a few MPa.
        let ratio =
            self.f_gain_m3_s_rad * (dphi - self.dphi_no_leak_rad) / dp / R_SLOPE_MEDIAN_M3_S_PA;
        let value = self.line.0 + self.line.1 * ratio;
        Ok(Prediction {
            value,
            lower: value - self.interval_half_width,
            upper: value + self.interval_half_width,
            level: self.interval_level,
            nominal_model: false,
        })
    }
}

impl crate::estimator::StepEstimator for PlateauEstimator {
    fn grid(&self) -> Grid {
        self.grid
    }
    fn signals(&self) -> &[Signal] {
        &[Signal::Ps, Signal::Phi]
    }
    fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError> {
        PlateauEstimator::predict(self, sample)
    }
    fn test_interval(
        &self,
        _steps: &[Prediction],
        _value: f64,
    ) -> (f64, f64, crate::estimator::IntervalBasis) {
        (
            self.interval_half_width,
            self.interval_level,
            crate::estimator::IntervalBasis::SimulatedOnly,
        )
    }
    fn target_range(&self) -> Option<(f64, f64)> {
        self.target_range
    }
}

#[cfg(all(test, feature = "solver"))]
mod tests {
    use super::*;
    use crate::estimator::StepEstimator;

    #[test]
    fn on_the_nominal_pump_the_plateaus_read_the_leakage_and_say_their_range() {
        // The steady state does not depend on the bulk moduli, so on the thesis's set (only
        // leakage and bulk moduli drawn) the flow balance alone nearly reads the leakage.
        let (ds, _) = crate::estimator::small_for_tests();
        let est = PlateauEstimator::calibrated(&ds.config.params, &ds, 0.9).unwrap();
        let rmse = est.training_rmse.unwrap();
        assert!(
            rmse < 0.015,
            "RMSE {rmse} on the thesis's set (0.007 when written)"
        );
        assert!((est.line.1 - 1.0).abs() < 0.1, "line {:?}", est.line);
        let (lo, hi) = StepEstimator::target_range(&est).unwrap();
        let factors: Vec<f64> = ds.factors.iter().map(|f| f.r_slope).collect();
        assert_eq!(lo, factors.iter().copied().fold(f64::INFINITY, f64::min));
        assert_eq!(
            hi,
            factors.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        );
        assert!(est.interval_half_width > 0.0 && est.check().is_ok());
        let sample = GridSample::from_dataset(&ds, 7);
        let p = est.predict(&sample).unwrap();
        assert!((p.value - ds.factors[7].r_slope).abs() < 0.03, "{p:?}");
    }

    #[test]
    fn a_damaged_baseline_is_refused_by_field() {
        let (ds, _) = crate::estimator::small_for_tests();
        let est = PlateauEstimator::calibrated(&ds.config.params, &ds, 0.9).unwrap();
        let broken = PlateauEstimator {
            line: (f64::NAN, 1.0),
            ..est.clone()
        };
        assert!(broken.check().unwrap_err().contains("line.0"));
        let broken = PlateauEstimator {
            interval_level: 1.0,
            ..est
        };
        assert!(broken.check().unwrap_err().contains("interval_level"));
    }

    #[test]
    fn a_blended_estimator_reads_the_weighted_mean_and_keeps_it_through_json() {
        use crate::estimator::{Estimator, EstimatorError, TrainConfig, train};
        let (ds, alone) = crate::estimator::small_for_tests();
        let no = std::sync::atomic::AtomicBool::new(false);
        let config = TrainConfig {
            plateau_weight: Some(0.25),
            ..alone.training.clone()
        };
        let blended = train(&ds, &config, &|_| {}, &no).unwrap();
        let baseline = PlateauEstimator::calibrated(&ds.config.params, &ds, 0.9).unwrap();
        for i in [3, 17, 41] {
            let sample = GridSample::from_dataset(&ds, i);
            let (a, b) = (
                alone.predict(&sample).unwrap(),
                baseline.predict(&sample).unwrap(),
            );
            let p = blended.predict(&sample).unwrap();
            assert!(
                (p.value - (0.75 * a.value + 0.25 * b.value)).abs() < 1e-12,
                "{p:?}"
            );
            // The windows' estimator's interval, around the blended value.
            assert!(((p.upper - p.lower) - (a.upper - a.lower)).abs() < 1e-12);
        }
        let back = Estimator::from_json(&blended.to_json()).unwrap();
        assert_eq!(back.plateau, blended.plateau);
        assert_ne!(back.content_hash, alone.content_hash);
        // A weight out of range, or a set of signals the baseline cannot read, is refused by
        // its field.
        for bad in [
            TrainConfig {
                plateau_weight: Some(1.5),
                ..config.clone()
            },
            TrainConfig {
                plateau_weight: Some(0.5),
                signals: vec![Signal::Ps, Signal::Pcp],
                ..config.clone()
            },
        ] {
            match train(&ds, &bad, &|_| {}, &no) {
                Err(EstimatorError::InvalidConfig { field, .. }) => {
                    assert_eq!(field, "plateau_weight")
                }
                other => panic!("{other:?}"),
            }
        }
        // A stored blend whose weight was edited out of range does not load.
        let mut damaged = blended.clone();
        damaged.plateau.as_mut().unwrap().weight = 0.0;
        damaged.content_hash = damaged.compute_hash();
        let err = Estimator::from_json(&damaged.to_json())
            .unwrap_err()
            .to_string();
        assert!(err.contains("`plateau`") && err.contains("weight"), "{err}");
    }
}
