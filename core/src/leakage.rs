//! The steady-state leakage fit of the thesis, Appendix C.1: case-drain flow logged at several
//! steady pump pressures (10 s at each of 10 levels from 1000 to 2800 psi, constant load flow),
//! fitted by least squares to `Q_leak = R_slope · Ps + y_int` (Table C.1).
//!
//! Two shapes of input, both a [`Log`] with Ps and the case-drain flow (temperature optional):
//! - a long log with plateaus: the pressure levels are found where the smoothed Ps stays within
//!   a tolerance for a minimum time; transitions are skipped, each plateau's edges trimmed, and
//!   Ps, Q and T averaged over what is left;
//! - a short table of one row per level (read with [`ReadOptions::for_leakage_fit`]).
//!
//! One point per level, unweighted, as in the thesis.
//!
//! [`ReadOptions::for_leakage_fit`]: crate::log::ReadOptions::for_leakage_fit

use crate::log::{Channel, Log, PSI_PA};
use serde::{Deserialize, Serialize};

/// How to read the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeakageInput {
    /// A table when the log has at most [`LeakageFitOptions::table_max_rows`] samples, else
    /// plateaus.
    #[default]
    Auto,
    /// Each row is a level.
    Table,
    /// Find the levels in a long log.
    Plateaus,
}

/// Settings of the fit. The defaults suit the thesis's test: levels 200 psi apart, held 10 s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeakageFitOptions {
    /// Table or plateaus (default: by length).
    pub input: LeakageInput,
    /// With `Auto`, logs of at most this many samples are tables (default 40).
    pub table_max_rows: usize,
    /// Moving-average window on Ps for finding plateaus, s (default 0.5).
    pub smoothing_s: f64,
    /// How far the smoothed Ps may stray from its plateau's running mean, Pa (default 50 psi,
    /// a quarter of the thesis's 200 psi steps).
    pub tolerance_pa: f64,
    /// Shortest plateau kept, after trimming, s (default 3).
    pub min_plateau_s: f64,
    /// Trimmed off each end of a plateau (the settling and the next transition), s (default 0.5).
    pub trim_s: f64,
    /// Levels at or below this pump pressure are left out (a pump at standby), Pa (default 0).
    pub min_pressure_pa: f64,
    /// Fewest levels fitted (default 3, the least for a line with a residual).
    pub min_levels: usize,
    /// Smallest spread of the levels' pressures, Pa (default 1 bar).
    pub min_pressure_spread_pa: f64,
}

impl Default for LeakageFitOptions {
    fn default() -> Self {
        Self {
            input: LeakageInput::Auto,
            table_max_rows: 40,
            smoothing_s: 0.5,
            tolerance_pa: 50.0 * PSI_PA,
            min_plateau_s: 3.0,
            trim_s: 0.5,
            min_pressure_pa: 0.0,
            min_levels: 3,
            min_pressure_spread_pa: 1e5,
        }
    }
}

/// One pressure level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeakageLevel {
    /// Mean pump pressure, Pa.
    pub pressure_pa: f64,
    /// Mean case-drain flow, m³/s.
    pub flow_m3_s: f64,
    /// Mean temperature, K, when the log has one.
    pub temperature_k: Option<f64>,
    /// Samples averaged.
    pub samples: usize,
    /// Where the averaged samples start, s from the log's first sample.
    pub start_s: f64,
    /// How long they last, s.
    pub duration_s: f64,
    /// Measured minus fitted flow, m³/s.
    pub residual_m3_s: f64,
}

/// The fitted line `Q_leak = R_slope · Ps + y_int`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeakageFit {
    /// Laminar leakage conductance R_slope, m³/(s·Pa).
    pub r_slope_m3_s_pa: f64,
    /// Intercept y_int, m³/s.
    pub y_int_m3_s: f64,
    /// Coefficient of determination over the levels.
    pub r_squared: f64,
    /// Root-mean-square residual over the levels, m³/s.
    pub rmse_m3_s: f64,
    /// The shape the log was read as (never `Auto`).
    pub input: LeakageInput,
    /// The levels fitted, in log order.
    pub levels: Vec<LeakageLevel>,
}

/// Why a leakage fit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LeakageError {
    /// The log lacks a channel the fit needs.
    #[error(
        "the log has no {}; the leakage fit needs pump pressure and case-drain flow",
        .0.description()
    )]
    MissingChannel(Channel),
    /// Fewer levels than [`LeakageFitOptions::min_levels`].
    #[error(
        "{found} pressure levels found; the fit needs at least {needed} (steady for {min_plateau_s} s \
         within {tolerance_pa:.0} Pa, above {min_pressure_pa:.0} Pa)"
    )]
    TooFewLevels {
        found: usize,
        needed: usize,
        min_plateau_s: f64,
        tolerance_pa: f64,
        min_pressure_pa: f64,
    },
    /// The levels' pressures are (nearly) the same.
    #[error(
        "the levels span {min_pa:.0} to {max_pa:.0} Pa; the fit needs a spread of at least {needed_pa:.0} Pa"
    )]
    NoPressureSpread {
        min_pa: f64,
        max_pa: f64,
        needed_pa: f64,
    },
    /// A level's mean flow is zero or negative: a sensor or scaling fault.
    #[error(
        "level {level} (at {pressure_pa:.0} Pa) has a case-drain flow of {flow_m3_s} m³/s; \
         expected a positive flow"
    )]
    NonPositiveFlow {
        /// 1-based, in log order.
        level: usize,
        pressure_pa: f64,
        flow_m3_s: f64,
    },
    /// The flow does not grow with the pressure: no leakage line (swapped or mislabelled
    /// channels, a flowmeter on the wrong line).
    #[error(
        "the case-drain flow does not rise with the pump pressure (fitted R_slope {r_slope_m3_s_pa:.3e} m³/(s·Pa) ≤ 0); \
         check that the pressure and flow channels are the pump's and the case drain's"
    )]
    NonPositiveSlope { r_slope_m3_s_pa: f64 },
    /// Pressures or flows so large that the sums overflow (not SI values?).
    #[error("the fit overflowed; expected pressures in Pa and flows in m³/s of physical size")]
    NotFinite,
    /// An option out of its range.
    #[error("option {name} = {value} is out of range; expected {expected}")]
    BadOption {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
}

/// Fit `Q_leak = R_slope · Ps + y_int` to the levels of `log`.
pub fn fit_leakage(log: &Log, options: &LeakageFitOptions) -> Result<LeakageFit, LeakageError> {
    check_options(options)?;
    let ps = log
        .get(Channel::Ps)
        .ok_or(LeakageError::MissingChannel(Channel::Ps))?;
    let q = log
        .get(Channel::CaseDrainFlow)
        .ok_or(LeakageError::MissingChannel(Channel::CaseDrainFlow))?;
    let temp = log.get(Channel::Temperature);
    let n = ps.len().min(q.len());
    let input = match options.input {
        LeakageInput::Auto if n <= options.table_max_rows => LeakageInput::Table,
        LeakageInput::Auto => LeakageInput::Plateaus,
        other => other,
    };
    let rate = log.sample_rate_hz;
    let spans: Vec<Vec<(usize, usize)>> = match input {
        LeakageInput::Table => (0..n).map(|i| vec![(i, i + 1)]).collect(),
        _ => plateaus(ps.get(..n).unwrap_or(ps), rate, options),
    };
    let mut levels: Vec<LeakageLevel> = spans
        .into_iter()
        .filter_map(|spans| {
            let samples: usize = spans.iter().map(|(a, b)| b - a).sum();
            let mean = |v: &[f64]| -> Option<f64> {
                let mut sum = 0.0;
                for &(a, b) in &spans {
                    sum += v.get(a..b)?.iter().sum::<f64>();
                }
                Some(sum / samples as f64)
            };
            let (first, last) = (spans.first()?.0, spans.last()?.1);
            let level = LeakageLevel {
                pressure_pa: mean(ps)?,
                flow_m3_s: mean(q)?,
                temperature_k: temp.and_then(mean),
                samples,
                start_s: first as f64 / rate,
                duration_s: (last - first) as f64 / rate,
                residual_m3_s: 0.0,
            };
            (samples > 0 && level.pressure_pa > options.min_pressure_pa).then_some(level)
        })
        .collect();

    if levels.len() < options.min_levels {
        return Err(LeakageError::TooFewLevels {
            found: levels.len(),
            needed: options.min_levels,
            min_plateau_s: options.min_plateau_s,
            tolerance_pa: options.tolerance_pa,
            min_pressure_pa: options.min_pressure_pa,
        });
    }
    if let Some((i, l)) = levels
        .iter()
        .enumerate()
        .find(|(_, l)| !(l.flow_m3_s > 0.0))
    {
        return Err(LeakageError::NonPositiveFlow {
            level: i + 1,
            pressure_pa: l.pressure_pa,
            flow_m3_s: l.flow_m3_s,
        });
    }
    let (min_pa, max_pa) = levels
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), l| {
            (lo.min(l.pressure_pa), hi.max(l.pressure_pa))
        });
    if !(max_pa - min_pa >= options.min_pressure_spread_pa) || max_pa == min_pa {
        return Err(LeakageError::NoPressureSpread {
            min_pa,
            max_pa,
            needed_pa: options.min_pressure_spread_pa,
        });
    }

    // Least squares about the means (pressures ~1e7 Pa, flows ~1e-4 m³/s).
    let k = levels.len() as f64;
    let p_mean = levels.iter().map(|l| l.pressure_pa).sum::<f64>() / k;
    let q_mean = levels.iter().map(|l| l.flow_m3_s).sum::<f64>() / k;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for l in &levels {
        let (dx, dy) = (l.pressure_pa - p_mean, l.flow_m3_s - q_mean);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let r_slope = sxy / sxx;
    let y_int = q_mean - r_slope * p_mean;
    let mut ss_res = 0.0;
    for l in &mut levels {
        l.residual_m3_s = l.flow_m3_s - (r_slope * l.pressure_pa + y_int);
        ss_res += l.residual_m3_s * l.residual_m3_s;
    }
    let r_squared = if syy > 0.0 { 1.0 - ss_res / syy } else { 1.0 };
    if ![r_slope, y_int, r_squared, ss_res]
        .iter()
        .all(|v| v.is_finite())
    {
        return Err(LeakageError::NotFinite);
    }
    if r_slope <= 0.0 {
        return Err(LeakageError::NonPositiveSlope {
            r_slope_m3_s_pa: r_slope,
        });
    }
    Ok(LeakageFit {
        r_slope_m3_s_pa: r_slope,
        y_int_m3_s: y_int,
        r_squared,
        rmse_m3_s: (ss_res / k).sqrt(),
        input,
        levels,
    })
}

fn check_options(o: &LeakageFitOptions) -> Result<(), LeakageError> {
    let checks: [(&'static str, f64, bool, &'static str); 6] = [
        ("smoothing_s", o.smoothing_s, o.smoothing_s >= 0.0, "≥ 0 s"),
        (
            "tolerance_pa",
            o.tolerance_pa,
            o.tolerance_pa > 0.0,
            "> 0 Pa",
        ),
        (
            "min_plateau_s",
            o.min_plateau_s,
            o.min_plateau_s >= 0.0,
            "≥ 0 s",
        ),
        ("trim_s", o.trim_s, o.trim_s >= 0.0, "≥ 0 s"),
        (
            "min_pressure_spread_pa",
            o.min_pressure_spread_pa,
            o.min_pressure_spread_pa >= 0.0,
            "≥ 0 Pa",
        ),
        (
            "min_levels",
            o.min_levels as f64,
            o.min_levels >= 2,
            "at least 2",
        ),
    ];
    for (name, value, ok, expected) in checks {
        if !(ok && value.is_finite()) {
            return Err(LeakageError::BadOption {
                name,
                value,
                expected,
            });
        }
    }
    if o.min_pressure_pa.is_nan() {
        return Err(LeakageError::BadOption {
            name: "min_pressure_pa",
            value: o.min_pressure_pa,
            expected: "a pressure in Pa",
        });
    }
    Ok(())
}

/// The plateaus of `ps`, each as the sample ranges `[a, b)` it is averaged over (more than one
/// when a spike interrupts it), trimmed, in order.
fn plateaus(ps: &[f64], rate_hz: f64, o: &LeakageFitOptions) -> Vec<Vec<(usize, usize)>> {
    let n = ps.len();
    if n == 0 {
        return Vec::new();
    }
    let samples = |s: f64| -> usize {
        let v = (s * rate_hz).round();
        if v.is_finite() && v > 0.0 {
            (v as usize).min(n)
        } else {
            0
        }
    };
    let smooth = moving_mean(ps, samples(o.smoothing_s).max(1));
    let trim = samples(o.trim_s);
    let min_len = samples(o.min_plateau_s).max(1);

    // Runs where the smoothed pressure stays within the tolerance of the run's running mean.
    struct Plateau {
        spans: Vec<(usize, usize)>,
        mean: f64,
        count: usize,
    }
    let mut found: Vec<Plateau> = Vec::new();
    let mut start = 0;
    while start < n {
        let mut sum = smooth[start];
        let mut end = start + 1;
        while let Some(&v) = smooth.get(end) {
            if (v - sum / (end - start) as f64).abs() > o.tolerance_pa {
                break;
            }
            sum += v;
            end += 1;
        }
        let (a, b) = (start + trim, end.saturating_sub(trim));
        if b > a && b - a >= min_len {
            let mean = sum / (end - start) as f64;
            let count = end - start;
            // A plateau interrupted by a spike continues the one before it.
            match found.last_mut() {
                Some(last) if (last.mean - mean).abs() <= o.tolerance_pa => {
                    last.spans.push((a, b));
                    last.mean = (last.mean * last.count as f64 + mean * count as f64)
                        / (last.count + count) as f64;
                    last.count += count;
                }
                _ => found.push(Plateau {
                    spans: vec![(a, b)],
                    mean,
                    count,
                }),
            }
        }
        start = end;
    }
    found.into_iter().map(|p| p.spans).collect()
}

/// Centred moving mean over `w` samples (shorter at the ends).
fn moving_mean(x: &[f64], w: usize) -> Vec<f64> {
    let n = x.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    let mut acc = 0.0;
    for v in x {
        acc += v;
        prefix.push(acc);
    }
    let half = w / 2;
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + w - half).min(n);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_mean_of_a_line_is_the_line_inside() {
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let m = moving_mean(&x, 5);
        for i in 2..18 {
            assert!((m[i] - x[i]).abs() < 1e-12);
        }
        assert_eq!(m.len(), 20);
        assert_eq!(moving_mean(&[], 3), Vec::<f64>::new());
    }

    #[test]
    fn plateaus_of_a_staircase() {
        let o = LeakageFitOptions {
            smoothing_s: 1.0,
            tolerance_pa: 1.0,
            min_plateau_s: 5.0,
            trim_s: 1.0,
            ..LeakageFitOptions::default()
        };
        // Three levels of 20 samples at 1 Hz, with a 2-sample spike in the middle one.
        let mut ps: Vec<f64> = [10.0, 20.0, 30.0]
            .iter()
            .flat_map(|&v| std::iter::repeat_n(v, 20))
            .collect();
        ps[30] = 100.0;
        ps[31] = 100.0;
        let p = plateaus(&ps, 1.0, &o);
        assert_eq!(p.len(), 3, "{p:?}");
        assert_eq!(p[0], [(1, 19)]);
        assert_eq!(p[1].len(), 2, "the spike splits the middle level: {p:?}");
        assert!(
            p[1].iter()
                .all(|&(a, b)| a > 20 && b < 40 && !(a..b).contains(&30))
        );
        assert_eq!(p[2], [(41, 59)]);
    }
}
