//! Monte Carlo training sets (thesis 4.2, Table 4.2): random leakage and bulk-modulus factors,
//! one simulated step test per sample, the signals stored on the estimator's grid.
//!
//! Generation is parallel (rayon) and deterministic for a seed whatever the thread count: each
//! sample draws its factors from its own generator, seeded from `(seed, index)`. Progress is
//! reported through a callback and a shared flag cancels between samples.

#[cfg(feature = "solver")]
use crate::grid::Alignment;
use crate::grid::{Grid, Signal};
use crate::params::{Factors, PumpParams};
use crate::scenario::StepTest;
#[cfg(feature = "solver")]
use crate::scenario::{simulate, simulate_onset_aligned};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
#[cfg(feature = "solver")]
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
#[cfg(feature = "solver")]
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A closed interval of a factor, dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FactorRange {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

/// Uniform ranges of the four factors (Table 4.2 by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FactorRanges {
    /// Leakage factor Y_rslope.
    pub r_slope: FactorRange,
    /// Y_bps.
    pub beta_ps: FactorRange,
    /// Y_bl.
    pub beta_l: FactorRange,
    /// Y_bcp.
    pub beta_cp: FactorRange,
}

impl Default for FactorRanges {
    fn default() -> Self {
        let b = Factors::TABLE_4_2_BOX;
        let r = |i: usize| FactorRange {
            min: b[i].0,
            max: b[i].1,
        };
        Self {
            r_slope: r(0),
            beta_ps: r(1),
            beta_l: r(2),
            beta_cp: r(3),
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetConfig {
    /// Number of samples.
    pub samples: usize,
    /// Seed of the factor draws.
    pub seed: u64,
    /// Factor ranges.
    pub ranges: FactorRanges,
    /// The nominal pump (factors multiply its medians).
    pub params: PumpParams,
    /// Orifices and solver of the step test (its window and points come from `grid`).
    pub test: StepTest,
    /// The estimator's grid.
    pub grid: Grid,
    /// Draws of the parameters a real pump and test circuit vary in besides the four factors;
    /// `None` (the default) is the thesis's training set, the nominal pump but for the factors.
    pub nuisance: Option<NuisanceRanges>,
    /// Samples of the nominal pump (the factors drawn, no nuisance) made after the `samples`
    /// with nuisance draws: the training set of the nominal-model branch
    /// ([`crate::estimator::NominalBranch`]), which reads a pump that is its type's model with
    /// the thesis's accuracy. Only with `nuisance`; 0 (the default) makes none.
    pub nominal_samples: usize,
}

/// The spread of the parameters a real pump of the type and its test circuit differ in besides
/// leakage and the bulk moduli (the lumped constants, the flow setting, the load orifices, the
/// margin at high pressure), drawn per sample so that an estimator trained on the set learns to
/// read leakage through them. Transducer gain and offset are the training noise's
/// ([`crate::estimator::NoiseConfig`]). All dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NuisanceRanges {
    /// Relative σ of each lumped constant of [`crate::rig::PERTURBED`] (normal, the factor held
    /// above 0.5).
    pub parameter_sigma: f64,
    /// Half-width of the uniform relative deviation of the load-sense orifice K_ls.
    pub k_ls_half_width: f64,
    /// Half-width of the uniform relative deviation of each load-orifice constant, before and
    /// after the step, drawn apart.
    pub k_load_half_width: f64,
    /// Range of the uniform relative change of the margin after the (rising) step.
    pub margin_shift: (f64, f64),
    /// Range of the uniform duration of the load valve's move, s ([`StepTest::valve_ramp_s`]);
    /// (0, 0), left out of the JSON, for a valve that switches at once.
    #[serde(skip_serializing_if = "no_ramp")]
    pub valve_ramp_s: (f64, f64),
}

fn no_ramp(r: &(f64, f64)) -> bool {
    *r == (0.0, 0.0)
}

impl Default for NuisanceRanges {
    /// The spread of the virtual rig's `typical` pump ([`crate::rig::Mismatch::Typical`]).
    fn default() -> Self {
        Self::of(crate::rig::Mismatch::Typical)
    }
}

impl NuisanceRanges {
    /// The spread the virtual rig draws its pumps from at `level`.
    pub fn of(level: crate::rig::Mismatch) -> Self {
        let m = level.spec();
        Self {
            parameter_sigma: m.parameter_sigma,
            k_ls_half_width: m.k_ls_half_width,
            k_load_half_width: m.k_load_half_width,
            margin_shift: m.margin_shift,
            valve_ramp_s: (0.0, 0.0),
        }
    }

    fn validate(&self) -> Result<(), DatasetError> {
        crate::rig::spread_problem(
            &[
                ("nuisance.parameter_sigma", self.parameter_sigma, 0.2),
                ("nuisance.k_ls_half_width", self.k_ls_half_width, 0.3),
                ("nuisance.k_load_half_width", self.k_load_half_width, 0.3),
            ],
            ("nuisance.margin_shift", self.margin_shift),
        )
        .map_or(Ok(()), |(field, reason)| {
            Err(DatasetError::InvalidConfig { field, reason })
        })?;
        let (lo, hi) = self.valve_ramp_s;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 0.02) {
            return Err(DatasetError::InvalidConfig {
                field: "nuisance.valve_ramp_s",
                reason: format!("must satisfy 0 ≤ low ≤ high ≤ 0.02 s (got {lo} … {hi})"),
            });
        }
        Ok(())
    }

    /// The pump and step test of one sample: `params` and `test` with this spread drawn from
    /// `rng`.
    pub fn draw(
        &self,
        params: &PumpParams,
        test: &StepTest,
        rng: &mut ChaCha8Rng,
    ) -> (PumpParams, StepTest) {
        let mut params = params.clone();
        let mut test = *test;
        let normal = |rng: &mut ChaCha8Rng| -> f64 { rng.sample(rand_distr::StandardNormal) };
        let uniform = |rng: &mut ChaCha8Rng, lo: f64, hi: f64| {
            if hi > lo {
                rng.random_range(lo..=hi)
            } else {
                lo
            }
        };
        for name in crate::rig::PERTURBED {
            let f = crate::rig::perturbed_field(&mut params, name);
            *f *= (1.0 + self.parameter_sigma * normal(rng)).max(0.5);
        }
        let (k, l) = (self.k_ls_half_width, self.k_load_half_width);
        params.k_ls_orifice_m2 *= uniform(rng, 1.0 - k, 1.0 + k);
        test.k_load_before_m2 *= uniform(rng, 1.0 - l, 1.0 + l);
        test.k_load_after_m2 *= uniform(rng, 1.0 - l, 1.0 + l);
        test.margin_after_factor *= 1.0 + uniform(rng, self.margin_shift.0, self.margin_shift.1);
        // Drawn last, and only when there is a range: sets without one draw as before.
        let (lo, hi) = self.valve_ramp_s;
        if hi > 0.0 {
            test.valve_ramp_s = uniform(rng, lo, hi);
        }
        (params, test)
    }
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            samples: 1000,
            seed: 1,
            ranges: FactorRanges::default(),
            params: PumpParams::default(),
            test: StepTest::default(),
            grid: Grid::default(),
            nuisance: None,
            nominal_samples: 0,
        }
    }
}

/// A sample whose simulation failed: reported, never silently dropped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleFailure {
    /// Sample index.
    pub index: usize,
    /// Its factors.
    pub factors: Factors,
    /// What went wrong.
    pub error: String,
}

/// A training set: factors and signals of every successful sample, and the failures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dataset {
    /// How it was made.
    pub config: DatasetConfig,
    /// Factors per successful sample.
    pub factors: Vec<Factors>,
    /// Signals, row-major: per sample Ps (Pa), then Pcp (Pa), then φ (rad), `grid.len()` each.
    pub signals: Vec<f64>,
    /// Samples that failed (by index in the draw order).
    pub failures: Vec<SampleFailure>,
}

/// Progress of a long computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Units done.
    pub done: usize,
    /// Units in all.
    pub total: usize,
}

impl Progress {
    /// Fraction done, 0–1.
    pub fn fraction(&self) -> f64 {
        if self.total == 0 {
            1.0
        } else {
            self.done as f64 / self.total as f64
        }
    }
}

/// Generation stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// The cancellation flag was raised.
    #[error("dataset generation cancelled after {done} of {total} samples")]
    Cancelled { done: usize, total: usize },
    /// The configuration is unusable.
    #[error("dataset config field `{field}` {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    /// The signals do not fill the grid for every sample (a damaged or hand-edited file).
    #[error(
        "the dataset holds {signals} signal values for {samples} samples of {row_len} columns each (expected {expected})"
    )]
    Shape {
        samples: usize,
        row_len: usize,
        signals: usize,
        expected: usize,
    },
    /// A factor or signal value is NaN or infinite.
    #[error("sample {sample}: `{column}` is {value}, not a finite number")]
    NonFinite {
        sample: usize,
        column: String,
        value: f64,
    },
}

/// The factors of sample `index` for `seed` (independent of thread count and of other samples).
pub fn draw_factors(ranges: &FactorRanges, seed: u64, index: usize) -> Factors {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    let mut u = |r: FactorRange| {
        if r.max > r.min {
            rng.random_range(r.min..=r.max)
        } else {
            r.min
        }
    };
    Factors {
        r_slope: u(ranges.r_slope),
        beta_ps: u(ranges.beta_ps),
        beta_l: u(ranges.beta_l),
        beta_cp: u(ranges.beta_cp),
    }
}

impl DatasetConfig {
    fn validate(&self) -> Result<(), DatasetError> {
        let bad = |field, reason: String| Err(DatasetError::InvalidConfig { field, reason });
        if self.samples == 0 {
            return bad("samples", "must be at least 1".into());
        }
        if self.grid.points < 3 || !(self.grid.t_end_s > self.grid.t_step_s) {
            return bad(
                "grid",
                format!(
                    "needs ≥ 3 points and t_end after the step (got {:?})",
                    self.grid
                ),
            );
        }
        for (field, r) in [
            ("ranges.r_slope", self.ranges.r_slope),
            ("ranges.beta_ps", self.ranges.beta_ps),
            ("ranges.beta_l", self.ranges.beta_l),
            ("ranges.beta_cp", self.ranges.beta_cp),
        ] {
            if !(r.min.is_finite() && r.max.is_finite() && r.min > 0.0 && r.max >= r.min) {
                return bad(
                    field,
                    format!("must satisfy 0 < min ≤ max (got {} … {})", r.min, r.max),
                );
            }
        }
        if let Some(n) = &self.nuisance {
            n.validate()?;
        }
        if self.nominal_samples > 0 && self.nuisance.is_none() {
            return bad(
                "nominal_samples",
                "needs nuisance ranges (without them every sample is of the nominal pump)".into(),
            );
        }
        Ok(())
    }

    /// Samples drawn in all: those with nuisance draws, then the nominal ones.
    pub fn total_samples(&self) -> usize {
        self.samples + self.nominal_samples
    }

    /// The step test of one sample: the configured orifices and solver on this grid's window.
    pub fn step_test(&self) -> StepTest {
        StepTest {
            t_end_s: self.grid.t_end_s,
            t_step_s: self.grid.t_step_s,
            points: self.grid.points,
            ..self.test
        }
    }
}

/// The pump and step test sample `index` is simulated with: the nominal pump with its factors,
/// and with nuisance ranges their own draw (from a stream of its own, so the factors are the
/// same with and without).
pub fn sample_setup(
    config: &DatasetConfig,
    factors: &Factors,
    index: usize,
) -> (PumpParams, StepTest) {
    let params = config.params.with_factors(factors);
    let test = config.step_test();
    match &config.nuisance {
        None => (params, test),
        Some(_) if index >= config.samples => (params, test),
        Some(n) => {
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ NUISANCE_STREAM);
            rng.set_stream(index as u64);
            n.draw(&params, &test, &mut rng)
        }
    }
}

/// Seeds the nuisance draws apart from the factors'.
const NUISANCE_STREAM: u64 = 0x6e75_6973_616e_6365;

/// Simulate one sample's signals on the grid (first point dropped), concatenated Ps, Pcp, φ,
/// with the window placed by the grid's alignment rule: the nominal pump with `factors`.
#[cfg(feature = "solver")]
pub fn simulate_sample(config: &DatasetConfig, factors: &Factors) -> Result<Vec<f64>, String> {
    simulate_setup(
        config,
        &config.params.with_factors(factors),
        &config.step_test(),
    )
}

/// Simulate one sample as [`generate`] does: with its nuisance draw when the set has one.
#[cfg(feature = "solver")]
pub fn simulate_drawn(
    config: &DatasetConfig,
    factors: &Factors,
    index: usize,
) -> Result<Vec<f64>, String> {
    let (params, test) = sample_setup(config, factors, index);
    simulate_setup(config, &params, &test)
}

#[cfg(feature = "solver")]
fn simulate_setup(
    config: &DatasetConfig,
    params: &PumpParams,
    test: &StepTest,
) -> Result<Vec<f64>, String> {
    let tr = match config.grid.alignment {
        Alignment::StepTime => simulate(params, test),
        Alignment::Onset { fraction } => {
            simulate_onset_aligned(params, test, fraction).map(|(tr, _delay)| tr)
        }
    }
    .map_err(|e| e.to_string())?;
    let mut row = Vec::with_capacity(3 * config.grid.len());
    for s in [&tr.ps_pa, &tr.pcp_pa, &tr.phi_rad] {
        row.extend_from_slice(&s[1..]);
    }
    Ok(row)
}

/// Generate the dataset on the current rayon pool.
#[cfg(feature = "solver")]
pub fn generate(
    config: &DatasetConfig,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Dataset, DatasetError> {
    config.validate()?;
    let total = config.total_samples();
    let done = AtomicUsize::new(0);
    // None: skipped after cancellation.
    type Outcome = Option<(Factors, Result<Vec<f64>, String>)>;
    let results: Vec<Outcome> = (0..total)
        .into_par_iter()
        .map(|index| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let factors = draw_factors(&config.ranges, config.seed, index);
            let row = simulate_drawn(config, &factors, index);
            progress(Progress {
                done: done.fetch_add(1, Ordering::Relaxed) + 1,
                total,
            });
            Some((factors, row))
        })
        .collect();
    if cancel.load(Ordering::Relaxed) {
        return Err(DatasetError::Cancelled {
            done: done.load(Ordering::Relaxed),
            total,
        });
    }
    let mut ds = Dataset {
        config: config.clone(),
        factors: Vec::with_capacity(total),
        signals: Vec::with_capacity(total * 3 * config.grid.len()),
        failures: Vec::new(),
    };
    for (index, r) in results.into_iter().enumerate() {
        let Some((factors, row)) = r else {
            return Err(DatasetError::Cancelled {
                done: done.load(Ordering::Relaxed),
                total,
            });
        };
        match row {
            Ok(row) => {
                ds.factors.push(factors);
                ds.signals.extend_from_slice(&row);
            }
            Err(error) => ds.failures.push(SampleFailure {
                index,
                factors,
                error,
            }),
        }
    }
    Ok(ds)
}

impl Dataset {
    /// The samples whose factors `keep` accepts, in order (failures are not kept).
    pub fn select(&self, keep: impl Fn(&Factors) -> bool) -> Dataset {
        let w = self.row_len();
        let mut out = Dataset {
            config: self.config.clone(),
            factors: Vec::new(),
            signals: Vec::new(),
            failures: Vec::new(),
        };
        for (i, f) in self.factors.iter().enumerate() {
            if keep(f) {
                out.factors.push(*f);
                out.signals.extend_from_slice(self.row(i));
            }
        }
        debug_assert!(out.signals.len() == out.factors.len() * w);
        out
    }

    /// Check a dataset read from a file: a usable configuration, signals that fill the grid for
    /// every sample, and finite factors and signals (the first bad value is named by sample and
    /// column). [`generate`] only makes valid datasets.
    pub fn validate(&self) -> Result<(), DatasetError> {
        self.config.validate()?;
        let expected = self.len() * self.row_len();
        if self.signals.len() != expected {
            return Err(DatasetError::Shape {
                samples: self.len(),
                row_len: self.row_len(),
                signals: self.signals.len(),
                expected,
            });
        }
        for (sample, f) in self.factors.iter().enumerate() {
            let named = [
                ("y_rslope", f.r_slope),
                ("y_bps", f.beta_ps),
                ("y_bl", f.beta_l),
                ("y_bcp", f.beta_cp),
            ];
            if let Some(&(column, value)) = named.iter().find(|(_, v)| !v.is_finite()) {
                return Err(DatasetError::NonFinite {
                    sample,
                    column: column.into(),
                    value,
                });
            }
        }
        if let Some(at) = self.signals.iter().position(|v| !v.is_finite()) {
            let w = self.row_len();
            return Err(DatasetError::NonFinite {
                sample: at / w,
                column: self.column_names().swap_remove(at % w),
                value: self.signals[at],
            });
        }
        Ok(())
    }

    /// Number of successful samples.
    pub fn len(&self) -> usize {
        self.factors.len()
    }

    /// True when no sample succeeded.
    pub fn is_empty(&self) -> bool {
        self.factors.is_empty()
    }

    /// Columns per sample (3 × grid length).
    pub fn row_len(&self) -> usize {
        3 * self.config.grid.len()
    }

    /// All signals of sample `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.row_len();
        &self.signals[i * w..(i + 1) * w]
    }

    /// One signal of sample `i` on the grid.
    pub fn signal(&self, i: usize, signal: Signal) -> &[f64] {
        let m = self.config.grid.len();
        &self.row(i)[signal.index() * m..(signal.index() + 1) * m]
    }

    /// Column names: `ps_pa@0.001338s`, … (signal, unit and time).
    pub fn column_names(&self) -> Vec<String> {
        let times = self.config.grid.times_s();
        Signal::ALL
            .iter()
            .flat_map(|s| {
                times
                    .iter()
                    .map(move |t| format!("{}_{}@{:.6}s", s.name(), s.unit().to_lowercase(), t))
            })
            .collect()
    }

    /// The samples with nuisance draws and the nominal pump's ([`DatasetConfig::nominal_samples`]),
    /// each a dataset of its own (the nominal one without nuisance ranges, so a thesis's
    /// training set). Failures go with their part.
    pub fn split_nominal(&self) -> (Dataset, Dataset) {
        let first_nominal = self.config.samples;
        let part = |nuisance, samples| Dataset {
            config: DatasetConfig {
                samples,
                nuisance,
                nominal_samples: 0,
                ..self.config.clone()
            },
            factors: Vec::new(),
            signals: Vec::new(),
            failures: Vec::new(),
        };
        let mut drawn = part(self.config.nuisance, self.config.samples);
        let mut nominal = part(None, self.config.nominal_samples);
        let mut failures = self.failures.iter().peekable();
        let mut sample = 0;
        for index in 0..self.config.total_samples() {
            let (into, first) = if index < first_nominal {
                (&mut drawn, 0)
            } else {
                (&mut nominal, first_nominal)
            };
            if let Some(f) = failures.next_if(|f| f.index == index) {
                into.failures.push(SampleFailure {
                    index: index - first,
                    ..f.clone()
                });
            } else if sample < self.len() {
                into.factors.push(self.factors[sample]);
                into.signals.extend_from_slice(self.row(sample));
                sample += 1;
            }
        }
        (drawn, nominal)
    }

    /// The first `n` samples and the rest (a hold-out split in draw order).
    pub fn split_at(&self, n: usize) -> (Dataset, Dataset) {
        let n = n.min(self.len());
        let w = self.row_len();
        let tail = Dataset {
            config: DatasetConfig {
                samples: self.len() - n,
                ..self.config.clone()
            },
            factors: self.factors[n..].to_vec(),
            signals: self.signals[n * w..].to_vec(),
            failures: Vec::new(),
        };
        (self.truncated(n), tail)
    }

    /// The first `n` samples (for learning-curve studies).
    pub fn truncated(&self, n: usize) -> Dataset {
        let n = n.min(self.len());
        Dataset {
            config: DatasetConfig {
                samples: n,
                ..self.config.clone()
            },
            factors: self.factors[..n].to_vec(),
            signals: self.signals[..n * self.row_len()].to_vec(),
            failures: self.failures.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "solver")]
    #[test]
    fn validation_names_what_a_damaged_dataset_got_wrong() {
        let config = DatasetConfig {
            samples: 3,
            ..Default::default()
        };
        let ds = generate(&config, &|_| {}, &AtomicBool::new(false)).unwrap();
        ds.validate().unwrap();

        let mut short = ds.clone();
        short.signals.truncate(ds.signals.len() - 10);
        let err = short.validate().unwrap_err().to_string();
        assert_eq!(
            err,
            "the dataset holds 2681 signal values for 3 samples of 897 columns each (expected 2691)"
        );

        let mut nan_signal = ds.clone();
        nan_signal.signals[897 + 299] = f64::NAN;
        let err = nan_signal.validate().unwrap_err().to_string();
        assert!(
            err.starts_with("sample 1: `pcp_pa@0.00")
                && err.ends_with("is NaN, not a finite number"),
            "{err}"
        );

        let mut nan_factor = ds.clone();
        nan_factor.factors[2].r_slope = f64::INFINITY;
        let err = nan_factor.validate().unwrap_err().to_string();
        assert_eq!(err, "sample 2: `y_rslope` is inf, not a finite number");

        let mut no_grid = ds;
        no_grid.config.grid.points = 0;
        assert!(matches!(
            no_grid.validate(),
            Err(DatasetError::InvalidConfig { field: "grid", .. })
        ));
    }

    #[test]
    fn draws_are_deterministic_per_index_and_inside_the_ranges() {
        let r = FactorRanges::default();
        assert_eq!(draw_factors(&r, 7, 3), draw_factors(&r, 7, 3));
        assert_ne!(draw_factors(&r, 7, 3), draw_factors(&r, 7, 4));
        assert_ne!(draw_factors(&r, 7, 3), draw_factors(&r, 8, 3));
        for i in 0..200 {
            let f = draw_factors(&r, 1, i);
            assert!((0.01..=1.99).contains(&f.r_slope) && (0.8..=1.2).contains(&f.beta_cp));
        }
    }

    #[test]
    fn nuisance_draws_leave_the_factors_alone_and_stay_in_their_ranges() {
        let plain = DatasetConfig::default();
        let config = DatasetConfig {
            nuisance: Some(NuisanceRanges::of(crate::rig::Mismatch::Harsh)),
            ..DatasetConfig::default()
        };
        let f = draw_factors(&config.ranges, config.seed, 5);
        assert_eq!(f, draw_factors(&plain.ranges, plain.seed, 5));
        let (p0, t0) = sample_setup(&plain, &f, 5);
        assert_eq!(
            (p0.clone(), t0),
            (plain.params.with_factors(&f), plain.step_test())
        );
        let (p, t) = sample_setup(&config, &f, 5);
        assert_eq!(
            (p.clone(), t),
            sample_setup(&config, &f, 5),
            "deterministic"
        );
        assert_ne!(p, p0);
        assert_ne!(sample_setup(&config, &f, 6).0, p);
        // The leakage and bulk moduli are the factors' alone; the flow setting and the load
        // orifices within their half-widths; the margin after the step within its shift.
        assert_eq!(p.r_slope_m3_s_pa, p0.r_slope_m3_s_pa);
        assert_eq!(p.beta_cp_pa, p0.beta_cp_pa);
        let rel = |a: f64, b: f64| a / b - 1.0;
        assert!(rel(p.k_ls_orifice_m2, p0.k_ls_orifice_m2).abs() <= 0.06);
        assert!(rel(t.k_load_before_m2, t0.k_load_before_m2).abs() <= 0.04);
        assert!(rel(t.k_load_after_m2, t0.k_load_after_m2).abs() <= 0.04);
        assert!((-0.08..=0.02).contains(&rel(t.margin_after_factor, 1.0)));
        let bad = DatasetConfig {
            nuisance: Some(NuisanceRanges {
                margin_shift: (0.1, -0.1),
                ..NuisanceRanges::default()
            }),
            ..DatasetConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(DatasetError::InvalidConfig {
                field: "nuisance.margin_shift",
                ..
            })
        ));
    }

    #[cfg(feature = "solver")]
    #[test]
    fn nominal_samples_follow_the_drawn_ones_without_nuisance_and_split_off() {
        let drawn = DatasetConfig {
            samples: 4,
            nuisance: Some(NuisanceRanges::of(crate::rig::Mismatch::Harsh)),
            ..DatasetConfig::default()
        };
        let config = DatasetConfig {
            nominal_samples: 3,
            ..drawn.clone()
        };
        let f = draw_factors(&config.ranges, config.seed, 5);
        assert_eq!(
            sample_setup(&config, &f, 5),
            (config.params.with_factors(&f), config.step_test()),
            "a nominal sample draws no nuisance"
        );
        assert_ne!(
            sample_setup(&config, &f, 3).0,
            config.params.with_factors(&f)
        );

        let ds = generate(&config, &|_| {}, &AtomicBool::new(false)).unwrap();
        assert_eq!(ds.len(), 7);
        let (with_nuisance, nominal) = ds.split_nominal();
        // The drawn part is what the set without nominal samples holds.
        let alone = generate(&drawn, &|_| {}, &AtomicBool::new(false)).unwrap();
        assert_eq!(with_nuisance, alone);
        assert_eq!((nominal.len(), nominal.config.nuisance), (3, None));
        assert_eq!(
            nominal.factors[0],
            draw_factors(&config.ranges, config.seed, 4)
        );
        let thesis = DatasetConfig {
            samples: 1,
            ..DatasetConfig::default()
        };
        assert_eq!(
            nominal.row(0),
            simulate_sample(&thesis, &nominal.factors[0]).unwrap()
        );

        // A failed sample goes with its part, numbered within it.
        let mut damaged = ds.clone();
        damaged.failures.push(SampleFailure {
            index: 5,
            factors: damaged.factors[5],
            error: "diverged".into(),
        });
        damaged.factors.remove(5);
        let row = damaged.row_len();
        damaged.signals.drain(5 * row..6 * row);
        let (a, b) = damaged.split_nominal();
        assert_eq!((a.len(), b.len()), (4, 2));
        assert_eq!(b.failures[0].index, 1);
        assert_eq!(b.factors[1], ds.factors[6]);

        assert!(matches!(
            DatasetConfig {
                nominal_samples: 3,
                ..DatasetConfig::default()
            }
            .validate(),
            Err(DatasetError::InvalidConfig {
                field: "nominal_samples",
                ..
            })
        ));
    }

    #[cfg(feature = "solver")]
    #[test]
    fn generation_is_the_same_on_one_thread_and_on_many_and_can_be_cancelled() {
        let config = DatasetConfig {
            samples: 12,
            ..Default::default()
        };
        let no_cancel = AtomicBool::new(false);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let a = one
            .install(|| generate(&config, &|_| {}, &no_cancel))
            .unwrap();
        let calls = AtomicUsize::new(0);
        let b = generate(
            &config,
            &|_| {
                calls.fetch_add(1, Ordering::Relaxed);
            },
            &no_cancel,
        )
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(calls.load(Ordering::Relaxed), 12);
        assert_eq!(a.len(), 12);
        assert_eq!(a.row_len(), 897);
        assert_eq!(a.column_names().len(), 897);
        let cancel = AtomicBool::new(true);
        assert!(matches!(
            generate(&config, &|_| {}, &cancel),
            Err(DatasetError::Cancelled { .. })
        ));
    }

    #[cfg(feature = "solver")]
    #[test]
    fn a_failing_sample_is_reported_with_its_factors() {
        // A step limit no transient can meet: every sample fails, and each is reported.
        let mut config = DatasetConfig {
            samples: 4,
            ..Default::default()
        };
        config.test.solver.max_steps = 20;
        let ds = generate(&config, &|_| {}, &AtomicBool::new(false)).unwrap();
        assert_eq!(ds.len(), 0);
        assert_eq!(ds.failures.len(), 4);
        for (i, f) in ds.failures.iter().enumerate() {
            assert_eq!(f.index, i);
            assert_eq!(f.factors, draw_factors(&config.ranges, config.seed, i));
            assert!(!f.error.is_empty());
        }
    }
}
