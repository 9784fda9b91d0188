//! The fit itself: Levenberg–Marquardt on the pump model of a step's windows (the module's
//! docs say what it frees and why).

use crate::dataset::DatasetConfig;
use crate::estimator::{Estimator, GridSample, PredictError, Prediction, StepEstimator};
use crate::grid::{Alignment, Grid, Signal};
use crate::params::{Factors, PumpParams};
use crate::scenario::{StepTest, simulate, simulate_onset_aligned};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::config::{ModelFitConfig, Parameter};

/// A fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The configuration is unusable.
    #[error("model-fit config {0}")]
    Config(String),
    /// The window does not fit the grid or lacks a signal.
    #[error(transparent)]
    Sample(#[from] PredictError),
    /// The model could not be simulated at the start.
    #[error("simulation at the start of the fit failed: {0}")]
    Simulation(String),
    /// The normal equations are singular.
    #[error("the fit's normal equations are singular")]
    Singular,
    /// The fit left the plausible range.
    #[error("the fit diverged: {name} = {value:.4} reached its bound")]
    Diverged { name: String, value: f64 },
}

/// One step's fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitResult {
    /// The fitted factors, in the order of [`ModelFitConfig::parameters`], –.
    pub values: Vec<f64>,
    /// Their covariance, row-major.
    pub covariance: Vec<f64>,
    /// The leakage factor and its interval from the covariance.
    pub prediction: Prediction,
    /// The start (the inner estimator's estimate).
    pub start: f64,
    /// Each channel's fitted gain and offset, in [`ModelFitConfig::signals`] order.
    pub channels: Vec<(f64, f64)>,
    /// Final cost (½ of the squared residual norm, priors included) and the reduced χ² of the
    /// data residuals.
    pub cost: f64,
    /// See `cost`.
    pub reduced_chi2: f64,
    /// Jacobians made.
    pub iterations: usize,
    /// Simulations run.
    pub simulations: usize,
}

/// The model-based estimator: a PCA [`Estimator`] gives the start, the fit gives the estimate.
#[derive(Debug)]
pub struct ModelFitEstimator {
    /// The start.
    pub inner: Estimator,
    /// The pump, step test and grid the simulations use (the inner estimator's training set's).
    pub setup: DatasetConfig,
    /// The fit.
    pub config: ModelFitConfig,
    /// Half-width of a whole test's interval, –, and its level (from
    /// [`ModelFitEstimator::with_test_interval`]; until then the inner estimator's).
    pub test_half_width: Option<(f64, f64)>,
    fallbacks: AtomicUsize,
    fits: AtomicUsize,
    failures: Mutex<Vec<String>>,
}

/// A copy with its own run counters, from zero.
impl Clone for ModelFitEstimator {
    fn clone(&self) -> Self {
        Self {
            inner: self.inner.clone(),
            setup: self.setup.clone(),
            config: self.config.clone(),
            test_half_width: self.test_half_width,
            fallbacks: AtomicUsize::new(0),
            fits: AtomicUsize::new(0),
            failures: Mutex::new(Vec::new()),
        }
    }
}

const MAX_KEPT_FAILURES: usize = 32;

/// Simulated steps behind [`ModelFitEstimator::standard`]'s test interval.
pub const SIMULATED_INTERVAL_STEPS: usize = 100;

/// A residual vector and the channels' gains and offsets behind it.
type Residual = (DVector<f64>, Vec<(f64, f64)>);

impl ModelFitEstimator {
    /// The estimator for `inner`'s grid, simulating as `setup` does. The nuisance draws of
    /// `setup` are not used (the fit's parameters take their place).
    pub fn new(
        inner: Estimator,
        setup: DatasetConfig,
        config: ModelFitConfig,
    ) -> Result<Self, FitError> {
        if setup.grid != inner.grid {
            return Err(FitError::Config(format!(
                "grid {:?} differs from the inner estimator's {:?}",
                setup.grid, inner.grid
            )));
        }
        if !config
            .parameters
            .iter()
            .any(|p| p.parameter == Parameter::RSlope)
        {
            return Err(FitError::Config("must fit the leakage factor".into()));
        }
        for p in &config.parameters {
            if let Parameter::Lumped(name) = &p.parameter
                && !crate::rig::PERTURBED.contains(&name.as_str())
            {
                return Err(FitError::Config(format!(
                    "unknown lumped constant `{name}`"
                )));
            }
            if !(p.step > 0.0 && p.bounds.0 < p.bounds.1 && p.prior_sigma > 0.0) {
                return Err(FitError::Config(format!(
                    "parameter {} needs a positive step and prior σ and ordered bounds",
                    p.parameter.name()
                )));
            }
        }
        if config.signals.is_empty() {
            return Err(FitError::Config("fits no signal".into()));
        }
        Ok(Self {
            inner,
            setup,
            config,
            test_half_width: None,
            fallbacks: AtomicUsize::new(0),
            fits: AtomicUsize::new(0),
            failures: Mutex::new(Vec::new()),
        })
    }

    /// The fit as the service and `pumpwatch train --method model-fit` build it: the default
    /// [`ModelFitConfig`] started from `inner`, simulating as `setup` does, and a test interval
    /// at `level` from [`SIMULATED_INTERVAL_STEPS`] simulated steps with `setup`'s nuisance
    /// ranges (the rig's `typical` spread when it has none: a fit is for pumps that are not
    /// the model) and a careful rig's instruments ([`crate::estimator::NoiseConfig::rig_instruments`]).
    pub fn standard(
        inner: Estimator,
        setup: &DatasetConfig,
        level: f64,
        seed: u64,
    ) -> Result<Self, FitError> {
        use crate::rig::Mismatch;
        let nuisance = setup
            .nuisance
            .unwrap_or_else(|| crate::dataset::NuisanceRanges::of(Mismatch::Typical));
        let setup = DatasetConfig {
            nominal_samples: 0,
            ..setup.clone()
        };
        Self::new(inner, setup, ModelFitConfig::default())?.with_simulated_test_interval(
            nuisance,
            &crate::estimator::NoiseConfig::rig_instruments(Mismatch::Typical),
            SIMULATED_INTERVAL_STEPS,
            seed,
            level,
        )
    }

    /// With a whole test's interval half-width at `level`.
    pub fn with_test_interval(mut self, half_width: f64, level: f64) -> Self {
        self.test_half_width = Some((half_width, level));
        self
    }

    /// With a whole test's interval from the split-conformal quantile at `level` of the fit's
    /// errors on `samples` simulated steps: `nuisance` drawn as a training set's (seed
    /// `seed`), the measurement errors of `noise` added (transducer gain and offset, white
    /// noise). Simulated only: it covers the mismatch the draws hold, not more.
    pub fn with_simulated_test_interval(
        self,
        nuisance: crate::dataset::NuisanceRanges,
        noise: &crate::estimator::NoiseConfig,
        samples: usize,
        seed: u64,
        level: f64,
    ) -> Result<Self, FitError> {
        use rand::SeedableRng;
        let config = DatasetConfig {
            samples,
            seed,
            nuisance: Some(nuisance),
            ..self.setup.clone()
        };
        let ds =
            crate::dataset::generate(&config, &|_| {}, &std::sync::atomic::AtomicBool::new(false))
                .map_err(|e| FitError::Config(e.to_string()))?;
        let errors: Vec<f64> = {
            use rayon::prelude::*;
            (0..ds.len())
                .into_par_iter()
                .filter_map(|i| {
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(noise.seed);
                    rng.set_stream(i as u64);
                    let mut sample = GridSample::from_dataset(&ds, i);
                    for s in Signal::ALL {
                        let v = match s {
                            Signal::Ps => sample.ps_pa.as_mut(),
                            Signal::Pcp => sample.pcp_pa.as_mut(),
                            Signal::Phi => sample.phi_rad.as_mut(),
                        };
                        if let Some(v) = v {
                            noise.apply(s, v, &mut rng);
                        }
                    }
                    let p = StepEstimator::predict(&self, &sample).ok()?;
                    Some(p.value - ds.factors[i].r_slope)
                })
                .collect()
        };
        if errors.len() < 10 {
            return Err(FitError::Config(format!(
                "only {} of {samples} calibration samples gave an estimate",
                errors.len()
            )));
        }
        let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
        let h = crate::estimator::conformal_half_width(&mut abs, level);
        Ok(self.with_test_interval(h, level))
    }

    /// Steps fitted and steps that fell back to the inner estimate, since made.
    pub fn counts(&self) -> (usize, usize) {
        (
            self.fits.load(Ordering::Relaxed),
            self.fallbacks.load(Ordering::Relaxed),
        )
    }

    /// The first few fallbacks' reasons.
    pub fn failures(&self) -> Vec<String> {
        self.failures.lock().map(|f| f.clone()).unwrap_or_default()
    }

    fn index_of_r_slope(&self) -> usize {
        self.config
            .parameters
            .iter()
            .position(|p| p.parameter == Parameter::RSlope)
            .expect("checked in new")
    }

    /// The pump and step test at factors `theta` (in the order of the fitted parameters; the
    /// others nominal), built as [`crate::dataset::sample_setup`] builds a sample's.
    pub fn setup_at(&self, theta: &[f64]) -> (PumpParams, StepTest) {
        let ps = &self.config.parameters;
        let get = |which: &Parameter| {
            ps.iter()
                .position(|p| &p.parameter == which)
                .map(|i| theta[i])
        };
        let factors = Factors {
            r_slope: get(&Parameter::RSlope).unwrap_or(1.0),
            beta_ps: get(&Parameter::BetaPs).unwrap_or(1.0),
            beta_l: get(&Parameter::BetaL).unwrap_or(1.0),
            beta_cp: get(&Parameter::BetaCp).unwrap_or(1.0),
        };
        let mut params = self.setup.params.with_factors(&factors);
        let mut test = self.setup.step_test();
        for (p, &v) in ps.iter().zip(theta) {
            match &p.parameter {
                Parameter::Lumped(name) => *crate::rig::perturbed_field(&mut params, name) *= v,
                Parameter::KLs => params.k_ls_orifice_m2 *= v,
                Parameter::KLoadBefore => test.k_load_before_m2 *= v,
                Parameter::KLoadAfter => test.k_load_after_m2 *= v,
                Parameter::MarginAfter => test.margin_after_factor *= v,
                _ => {}
            }
        }
        (params, test)
    }

    /// The simulated window at `theta`: per fitted signal its values on the grid.
    pub fn simulate_at(&self, theta: &[f64]) -> Result<Vec<Vec<f64>>, String> {
        let (params, test) = self.setup_at(theta);
        let tr = match self.setup.grid.alignment {
            Alignment::StepTime => simulate(&params, &test),
            Alignment::Onset { fraction } => {
                simulate_onset_aligned(&params, &test, fraction).map(|(tr, _)| tr)
            }
        }
        .map_err(|e| e.to_string())?;
        Ok(self
            .config
            .signals
            .iter()
            .map(|s| {
                let v = match s {
                    Signal::Ps => &tr.ps_pa,
                    Signal::Pcp => &tr.pcp_pa,
                    Signal::Phi => &tr.phi_rad,
                };
                v[1..].to_vec()
            })
            .collect())
    }

    fn measured<'a>(&self, sample: &'a GridSample) -> Result<Vec<&'a [f64]>, PredictError> {
        let grid: Grid = self.setup.grid;
        if sample.grid != grid {
            return Err(PredictError::GridMismatch {
                expected: grid,
                got: sample.grid,
            });
        }
        self.config
            .signals
            .iter()
            .map(|&s| {
                let v = sample.get(s).ok_or(PredictError::MissingSignal(s))?;
                if v.len() != grid.len() {
                    return Err(PredictError::LengthMismatch {
                        signal: s,
                        expected: grid.len(),
                        got: v.len(),
                    });
                }
                if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                    return Err(PredictError::NonFinite { signal: s, index });
                }
                Ok(v)
            })
            .collect()
    }

    /// The weighted residual of the data at `theta` (the channels' gains and offsets projected
    /// out), the prior residuals after it; and the channels' gains and offsets.
    fn residual(&self, measured: &[&[f64]], theta: &[f64]) -> Result<Residual, String> {
        let sim = self.simulate_at(theta)?;
        let m = self.setup.grid.len();
        let np = self.prior_count();
        let mut r = DVector::zeros(measured.len() * (m + 2) + np);
        let mut channels = Vec::with_capacity(measured.len());
        let mut at = 0;
        for ((&s, y), x) in self.config.signals.iter().zip(measured).zip(&sim) {
            let sigma = self.config.noise_scale.get(s);
            let sg = self.config.gain_sigma.get(s);
            let so = self.config.offset_sigma.get(s);
            let (g, o) = project(y, x, sigma, sg, so);
            for k in 0..m {
                r[at + k] = (y[k] - (g * x[k] + o)) / sigma;
            }
            at += m;
            r[at] = if sg > 0.0 { (g - 1.0) / sg } else { 0.0 };
            r[at + 1] = if so > 0.0 { o / so } else { 0.0 };
            at += 2;
            channels.push((g, o));
        }
        for (p, &v) in self.config.parameters.iter().zip(theta) {
            if p.prior_sigma.is_finite() {
                r[at] = (v - p.prior_mean) / p.prior_sigma;
                at += 1;
            }
        }
        if r.iter().any(|v| !v.is_finite()) {
            return Err("non-finite residual".into());
        }
        Ok((r, channels))
    }

    fn prior_count(&self) -> usize {
        self.config
            .parameters
            .iter()
            .filter(|p| p.prior_sigma.is_finite())
            .count()
    }

    /// The forward-difference Jacobian of the residual at `theta` (`r0` the residual there).
    pub fn jacobian(&self, sample: &GridSample, theta: &[f64]) -> Result<DMatrix<f64>, FitError> {
        let measured = self.measured(sample)?;
        let (r0, _) = self
            .residual(&measured, theta)
            .map_err(FitError::Simulation)?;
        self.jacobian_from(&measured, theta, &r0)
            .map_err(FitError::Simulation)
    }

    fn jacobian_from(
        &self,
        measured: &[&[f64]],
        theta: &[f64],
        r0: &DVector<f64>,
    ) -> Result<DMatrix<f64>, String> {
        let p = theta.len();
        let mut j = DMatrix::zeros(r0.len(), p);
        for (k, fp) in self.config.parameters.iter().enumerate() {
            let mut t = theta.to_vec();
            // Step away from the upper bound.
            let h = if t[k] + fp.step > fp.bounds.1 {
                -fp.step
            } else {
                fp.step
            };
            t[k] += h;
            let (r, _) = self.residual(measured, &t)?;
            j.set_column(k, &((r - r0) / h));
        }
        Ok(j)
    }

    /// Fit one step's windows, starting from the inner estimate.
    pub fn fit(&self, sample: &GridSample) -> Result<FitResult, FitError> {
        let start = self.inner.predict(sample)?.value;
        self.fit_from(sample, start)
    }

    /// Fit one step's windows from leakage factor `start` (the nuisance at their prior means).
    pub fn fit_from(&self, sample: &GridSample, start: f64) -> Result<FitResult, FitError> {
        let measured = self.measured(sample)?;
        let ps = &self.config.parameters;
        let ir = self.index_of_r_slope();
        let mut theta: Vec<f64> = ps.iter().map(|p| p.prior_mean).collect();
        theta[ir] = start.clamp(ps[ir].bounds.0, ps[ir].bounds.1);
        let mut sims = 1;
        let (mut r, mut channels) = self
            .residual(&measured, &theta)
            .map_err(FitError::Simulation)?;
        let mut cost = 0.5 * r.norm_squared();
        let p = theta.len();
        let mut lambda = 1e-3;
        let mut iterations = 0;
        let mut jac;
        loop {
            jac = self
                .jacobian_from(&measured, &theta, &r)
                .map_err(FitError::Simulation)?;
            sims += p;
            iterations += 1;
            let a = jac.transpose() * &jac;
            let g = jac.transpose() * &r;
            let diag: Vec<f64> = (0..p).map(|i| a[(i, i)].max(1e-12)).collect();
            let mut accepted = false;
            let mut small_step = false;
            let mut decrease = 0.0;
            for _ in 0..8 {
                let mut damped = a.clone();
                for (i, d) in diag.iter().enumerate() {
                    damped[(i, i)] += lambda * d;
                }
                let Some(chol) = damped.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let delta = chol.solve(&(-&g));
                let mut trial = theta.clone();
                for (k, fp) in ps.iter().enumerate() {
                    trial[k] = (theta[k] + delta[k]).clamp(fp.bounds.0, fp.bounds.1);
                }
                small_step = ps.iter().enumerate().all(|(k, fp)| {
                    (trial[k] - theta[k]).abs() < self.config.step_tolerance * fp.step
                });
                sims += 1;
                match self.residual(&measured, &trial) {
                    Ok((rn, cn)) if 0.5 * rn.norm_squared() < cost => {
                        let new_cost = 0.5 * rn.norm_squared();
                        decrease = (cost - new_cost) / cost.max(f64::MIN_POSITIVE);
                        theta = trial;
                        r = rn;
                        channels = cn;
                        cost = new_cost;
                        lambda = (lambda / 3.0).max(1e-9);
                        accepted = true;
                        break;
                    }
                    _ => {
                        lambda *= 4.0;
                        if small_step {
                            break;
                        }
                    }
                }
            }
            let converged = !accepted
                || small_step
                || decrease < self.config.cost_tolerance
                || iterations >= self.config.max_iterations;
            if converged {
                break;
            }
        }
        for (k, fp) in ps.iter().enumerate() {
            let (lo, hi) = fp.bounds;
            let span = 1e-9 * (hi - lo);
            if theta[k] <= lo + span || theta[k] >= hi - span {
                return Err(FitError::Diverged {
                    name: fp.parameter.name(),
                    value: theta[k],
                });
            }
        }
        // Covariance from the last Jacobian, scaled by the reduced χ² of the data residuals.
        let a = jac.transpose() * &jac;
        let inv = a.try_inverse().ok_or(FitError::Singular)?;
        let n_data = self.config.signals.len() * self.setup.grid.len();
        let data_ss: f64 = {
            let m = self.setup.grid.len();
            (0..self.config.signals.len())
                .map(|c| {
                    let from = c * (m + 2);
                    r.rows(from, m).norm_squared()
                })
                .sum()
        };
        let reduced_chi2 = data_ss / (n_data.saturating_sub(p)).max(1) as f64;
        let cov = inv * reduced_chi2.max(1.0);
        let var = cov[(ir, ir)];
        if !(var.is_finite() && var >= 0.0) {
            return Err(FitError::Singular);
        }
        let z = normal_quantile(0.5 + 0.5 * self.config.interval_level);
        let value = theta[ir];
        let h = z * var.sqrt();
        Ok(FitResult {
            prediction: Prediction {
                value,
                lower: value - h,
                upper: value + h,
                level: self.config.interval_level,
                nominal_model: false,
            },
            covariance: cov.transpose().iter().copied().collect(),
            values: theta,
            start,
            channels,
            cost,
            reduced_chi2,
            iterations,
            simulations: sims,
        })
    }
}

/// The gain and offset minimising `Σ((y − g·x − o)/σ)² + ((g − 1)/σ_g)² + (o/σ_o)²` (a σ of 0
/// holds that one at 1 or 0).
fn project(y: &[f64], x: &[f64], sigma: f64, sg: f64, so: f64) -> (f64, f64) {
    let w = 1.0 / (sigma * sigma);
    let n = x.len() as f64;
    let (sx, sy) = (x.iter().sum::<f64>(), y.iter().sum::<f64>());
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    match (sg > 0.0, so > 0.0) {
        (false, false) => (1.0, 0.0),
        (false, true) => {
            let pg = 1.0 / (so * so);
            (1.0, w * (sy - sx) / (w * n + pg))
        }
        (true, false) => {
            let pg = 1.0 / (sg * sg);
            ((w * sxy + pg) / (w * sxx + pg), 0.0)
        }
        (true, true) => {
            let (pg, po) = (1.0 / (sg * sg), 1.0 / (so * so));
            let (a11, a12, a22) = (w * sxx + pg, w * sx, w * n + po);
            let (b1, b2) = (w * sxy + pg, w * sy);
            let det = a11 * a22 - a12 * a12;
            if !(det.is_finite() && det > 0.0) {
                return (1.0, 0.0);
            }
            ((b1 * a22 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det)
        }
    }
}

/// The standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549671010352485,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

impl StepEstimator for ModelFitEstimator {
    fn grid(&self) -> Grid {
        self.setup.grid
    }
    fn signals(&self) -> &[Signal] {
        &self.config.signals
    }
    fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError> {
        let start = self.inner.predict(sample)?;
        self.fits.fetch_add(1, Ordering::Relaxed);
        match self.fit_from(sample, start.value) {
            Ok(f) => Ok(f.prediction),
            Err(FitError::Sample(e)) => Err(e),
            Err(e) => {
                self.fallbacks.fetch_add(1, Ordering::Relaxed);
                if let Ok(mut f) = self.failures.lock()
                    && f.len() < MAX_KEPT_FAILURES
                {
                    f.push(format!("start {:.3}: {e}", start.value));
                }
                Ok(start)
            }
        }
    }
    fn test_interval(
        &self,
        steps: &[Prediction],
        value: f64,
    ) -> (f64, f64, crate::estimator::IntervalBasis) {
        match self.test_half_width {
            Some((h, level)) => (h, level, crate::estimator::IntervalBasis::SimulatedOnly),
            None => self.inner.test_interval(steps, value),
        }
    }
    fn target_range(&self) -> Option<(f64, f64)> {
        self.inner.target_range()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::PerSignal;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// A small PCA start (its accuracy does not matter: the fits start from given values).
    fn estimator(config: ModelFitConfig) -> ModelFitEstimator {
        let (ds, inner) = crate::estimator::small_for_tests();
        ModelFitEstimator::new(inner, ds.config, config).unwrap()
    }

    fn window(est: &ModelFitEstimator, theta: &[f64]) -> GridSample {
        let sim = est.simulate_at(theta).unwrap();
        GridSample {
            grid: est.setup.grid,
            ps_pa: Some(sim[0].clone()),
            pcp_pa: Some(sim[1].clone()),
            phi_rad: Some(sim[2].clone()),
        }
    }

    #[test]
    fn a_noise_free_window_gives_back_its_leakage_from_a_wrong_start() {
        // The nuisance at their prior means: the truth is the cost's minimum.
        let est = estimator(ModelFitConfig::default());
        let mut theta: Vec<f64> = est.config.parameters.iter().map(|p| p.prior_mean).collect();
        theta[0] = 0.8;
        let fit = est.fit_from(&window(&est, &theta), 1.3).unwrap();
        let y = fit.prediction.value;
        assert!((y - 0.8).abs() < 0.005, "fitted {y} from 1.3, truth 0.8");
        assert!(fit.prediction.lower < y && y < fit.prediction.upper);
        assert!(fit.reduced_chi2 < 0.01, "χ²/ν {}", fit.reduced_chi2);

        // The nuisance off their means: with the default noise scale the priors pull them
        // back and the leakage with them (by 0.016 here: the margin, 0.9σ off, is weakly
        // seen); weighted as a clean window deserves, the data win.
        theta[1] = 1.05;
        theta[2] = 0.95;
        theta[4] = 0.99;
        theta[5] = 1.03;
        let sharp = estimator(ModelFitConfig {
            noise_scale: PerSignal {
                ps: 0.005e6,
                pcp: 0.005e6,
                phi: 0.005f64.to_radians(),
            },
            ..ModelFitConfig::default()
        });
        let sample = window(&sharp, &theta);
        let y = sharp.fit_from(&sample, 1.3).unwrap().prediction.value;
        assert!((y - 0.8).abs() < 0.01, "fitted {y} from 1.3, truth 0.8");
    }

    #[test]
    fn the_covariance_shrinks_with_less_noise() {
        let est = estimator(ModelFitConfig {
            noise_scale: PerSignal {
                ps: 0.01e6,
                pcp: 0.01e6,
                phi: 0.01f64.to_radians(),
            },
            ..ModelFitConfig::default()
        });
        let mut theta: Vec<f64> = est.config.parameters.iter().map(|p| p.prior_mean).collect();
        theta[0] = 1.0;
        let clean = window(&est, &theta);
        let noisy = |sigma_mpa: f64| {
            let mut s = clean.clone();
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let n = Normal::new(0.0, 1.0).unwrap();
            for (v, scale) in [
                (s.ps_pa.as_mut().unwrap(), sigma_mpa * 1e6),
                (s.pcp_pa.as_mut().unwrap(), sigma_mpa * 1e6),
                (s.phi_rad.as_mut().unwrap(), (sigma_mpa).to_radians()),
            ] {
                for x in v.iter_mut() {
                    *x += scale * n.sample(&mut rng);
                }
            }
            est.fit_from(&s, 1.0).unwrap()
        };
        let (loud, quiet) = (noisy(0.1), noisy(0.03));
        let var = |f: &FitResult| f.covariance[0];
        assert!(
            var(&quiet) < 0.5 * var(&loud),
            "σ_Y {} at 0.03 MPa vs {} at 0.1 MPa",
            var(&quiet).sqrt(),
            var(&loud).sqrt()
        );
        assert!((quiet.prediction.value - 1.0).abs() < (loud.prediction.value - 1.0).abs() + 0.02);
    }

    #[test]
    fn a_failing_fit_falls_back_to_the_start_and_is_recorded() {
        // A step limit no transient can meet: every simulation fails.
        let mut est = estimator(ModelFitConfig::default());
        let theta: Vec<f64> = est.config.parameters.iter().map(|p| p.prior_mean).collect();
        let sample = window(&est, &theta);
        est.setup.test.solver.max_steps = 5;
        assert!(matches!(
            est.fit_from(&sample, 1.0),
            Err(FitError::Simulation(_))
        ));
        let start = est.inner.predict(&sample).unwrap();
        let p = StepEstimator::predict(&est, &sample).unwrap();
        assert_eq!(p, start);
        assert_eq!(est.counts(), (1, 1));
        assert_eq!(est.failures().len(), 1);
        // A window off the grid is the caller's error, not a fallback.
        let mut short = sample.clone();
        short.ps_pa.as_mut().unwrap().pop();
        assert!(StepEstimator::predict(&est, &short).is_err());
    }

    #[test]
    fn the_projection_recovers_a_gain_and_offset() {
        let x: Vec<f64> = (0..50).map(|i| 1e6 + 1e5 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 1.02 * v + 3e4).collect();
        let (g, o) = project(&y, &x, 1e3, 1.0, 1e7);
        assert!((g - 1.02).abs() < 1e-6 && (o - 3e4).abs() < 1.0, "{g} {o}");
        assert_eq!(project(&y, &x, 1e3, 0.0, 0.0), (1.0, 0.0));
        assert!((normal_quantile(0.95) - 1.644_853_6).abs() < 1e-6);
    }
}
