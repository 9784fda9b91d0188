//! Load steps in a test log (thesis 5.1, Appendix C.3): find every rising and falling step of the
//! pump pressure, place the estimator's window on each by the onset rule, reject the steps that
//! cannot be compared with the training set, and cut the signals onto the estimator's grid.
//!
//! # The onset rule
//! A step's *onset* is the time at which the pump pressure, rising from its level before the step
//! towards its level after it, passes `before + fraction·(after − before)` (`fraction` = 0.1 by
//! default): found by going back from the half-height crossing to the last sample below that
//! threshold and interpolating linearly to the next sample. The estimator's window is then placed
//! so that the onset falls on the grid's step time (0.05 s): the window is
//! `[onset − t_step, onset − t_step + t_end]`.
//!
//! The same function, [`onset_time_s`], aligns the simulated training transients (see
//! `scenario::simulate_onset_aligned`): there `before` and `after` are the exact steady states and
//! the pressure is the simulated one; on a log they are medians of the zero-phase filtered
//! pressure over the window's first 45 ms and last 50 ms. The instant the valve moved is never
//! needed, so simulated and measured windows line up to a fraction of a sample.

pub use crate::grid::DEFAULT_ONSET_FRACTION;
use crate::grid::Grid;
use serde::{Deserialize, Serialize};

/// Level of the pressure before and after a step, Pa. NaN where a level could not be measured
/// (too few samples around the crossing in a slow log); JSON writes that as `null`, which reads
/// back as NaN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Levels {
    /// Level before the step, Pa.
    #[serde(deserialize_with = "nan_if_null")]
    pub before_pa: f64,
    /// Level after the step, Pa.
    #[serde(deserialize_with = "nan_if_null")]
    pub after_pa: f64,
}

fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl Levels {
    /// Both levels, when both were measured.
    pub fn measured(&self) -> Option<(f64, f64)> {
        (self.before_pa.is_finite() && self.after_pa.is_finite())
            .then_some((self.before_pa, self.after_pa))
    }

    /// `after − before`, Pa (negative for a falling step).
    pub fn height(&self) -> f64 {
        self.after_pa - self.before_pa
    }

    fn at(&self, fraction: f64) -> f64 {
        self.before_pa + fraction * self.height()
    }
}

/// The onset of a step in `x` (uniform samples, the first at `t_first_s`, spacing `dt_s`): see
/// the module docs. Works for rising and falling steps (the sign of `levels.height()`). The step
/// is the last crossing of half height in `x`; `None` when there is none, or when no sample
/// before it lies short of the threshold.
pub fn onset_time_s(
    x: &[f64],
    t_first_s: f64,
    dt_s: f64,
    levels: Levels,
    fraction: f64,
) -> Option<f64> {
    let sign = levels.height().signum();
    if sign == 0.0 {
        return None;
    }
    // Work on a rising copy of the problem: y = sign·x.
    let half = sign * levels.at(0.5);
    let threshold = sign * levels.at(fraction);
    // The last crossing of half height (x[m−1] below, x[m] at or above it).
    let m = (1..x.len())
        .rev()
        .find(|&m| sign * x[m] >= half && sign * x[m - 1] < half)?;
    let j = (0..m).rev().find(|&j| sign * x[j] < threshold)?;
    let (a, b) = (sign * x[j], sign * x[j + 1]);
    let frac = if b > a {
        ((threshold - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Some(t_first_s + (j as f64 + frac) * dt_s)
}

/// Which way the pressure steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepDirection {
    /// Load pressure up (the load orifice closes): the test step.
    Rising,
    /// Load pressure down.
    Falling,
}

/// Why a detected step is not used for prediction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum StepRejection {
    /// Falling steps are reported but not used (the training set holds rising steps).
    Falling,
    /// The swash angle rested on its full-stroke stop: the pump saturated (lost its margin).
    Saturated {
        /// Time the angle spent at the stop inside the window, s.
        contact_s: f64,
        /// Largest swash angle in the window, rad.
        peak_phi_rad: f64,
        /// The full-stroke angle, rad.
        limit_rad: f64,
    },
    /// The window would begin before the log does.
    CutOffAtStart {
        /// Window start, s.
        window_start_s: f64,
        /// First sample, s.
        log_start_s: f64,
    },
    /// The window would end after the log does.
    CutOffAtEnd {
        /// Window end, s.
        window_end_s: f64,
        /// Last sample, s.
        log_end_s: f64,
    },
    /// The previous step had not settled when this window begins.
    TooSoonAfterPrevious {
        /// Time from the previous step to this window's start, s.
        gap_s: f64,
        /// Quiet time required, s.
        needed_s: f64,
    },
    /// The next step begins inside this window.
    InterruptedByNext {
        /// When the next step crosses half height, s.
        next_s: f64,
        /// Window end, s.
        window_end_s: f64,
    },
    /// The step is smaller than a load step.
    TooSmall {
        /// |after − before|, Pa.
        height_pa: f64,
        /// Smallest accepted height, Pa.
        min_pa: f64,
    },
    /// No onset could be placed (the pressure never settled before the step).
    NoOnset,
}

impl std::fmt::Display for StepRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::Falling => write!(f, "falling step (reported, not used)"),
            Self::Saturated {
                contact_s,
                peak_phi_rad,
                limit_rad,
            } => write!(
                f,
                "swash angle at its full-stroke stop ({:.2}°, peak {:.2}°) for {:.0} ms: the pump saturated",
                limit_rad.to_degrees(),
                peak_phi_rad.to_degrees(),
                contact_s * 1e3
            ),
            Self::CutOffAtStart {
                window_start_s,
                log_start_s,
            } => write!(
                f,
                "window starts at {window_start_s:.3} s, before the log's first sample at {log_start_s:.3} s"
            ),
            Self::CutOffAtEnd {
                window_end_s,
                log_end_s,
            } => write!(
                f,
                "window ends at {window_end_s:.3} s, after the log's last sample at {log_end_s:.3} s"
            ),
            Self::TooSoonAfterPrevious { gap_s, needed_s } => write!(
                f,
                "only {gap_s:.3} s after the previous step (needs {needed_s:.3} s to settle)"
            ),
            Self::InterruptedByNext {
                next_s,
                window_end_s,
            } => write!(
                f,
                "the next step at {next_s:.3} s begins before the window ends at {window_end_s:.3} s"
            ),
            Self::TooSmall { height_pa, min_pa } => write!(
                f,
                "step of {:.2} MPa is smaller than a load step ({:.2} MPa)",
                height_pa / 1e6,
                min_pa / 1e6
            ),
            Self::NoOnset => write!(f, "no onset: the pressure was not steady before the step"),
        }
    }
}

/// How steps are found and judged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepDetectionConfig {
    /// Onset threshold as a fraction of the step height, –.
    pub onset_fraction: f64,
    /// Smallest pressure change counted as a load step, Pa.
    pub min_step_pa: f64,
    /// Quiet time required between the previous step and this window's start, s (the slowest
    /// corner of the factor box settles to 2 % in 0.29 s).
    pub min_quiet_s: f64,
    /// A swash angle within this of the full-stroke angle counts as at the stop, rad.
    pub saturation_margin_rad: f64,
    /// Longest stop contact still accepted, s. A brief touch at the overshoot peak is kept: the
    /// model's penalty stop reproduces it and the training set holds such responses (at the
    /// standard test, pumps with Y_rslope ≳ 1.6 touch the stop for 15–35 ms). Longer contact, or
    /// a settled angle at the stop, means the pump could not hold its margin.
    pub max_stop_contact_s: f64,
    /// Use falling steps too (off: the training set holds rising steps).
    pub use_falling: bool,
}

impl Default for StepDetectionConfig {
    fn default() -> Self {
        Self {
            onset_fraction: DEFAULT_ONSET_FRACTION,
            min_step_pa: 2.0e6,
            min_quiet_s: 0.3,
            saturation_margin_rad: 0.2f64.to_radians(),
            max_stop_contact_s: 0.05,
            use_falling: false,
        }
    }
}

/// One step found in a log.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectedStep {
    /// 1-based position among the log's steps.
    pub number: usize,
    /// Rising or falling.
    pub direction: StepDirection,
    /// The onset (see the module docs), s on the log's clock.
    pub onset_s: f64,
    /// Pump pressure before and after, Pa.
    pub levels: Levels,
    /// The estimator's window on the log's clock, s.
    pub window_start_s: f64,
    /// End of the window, s.
    pub window_end_s: f64,
    /// Time the swash angle spent at its full-stroke stop inside the window, s (0 without φ).
    pub stop_contact_s: f64,
    /// `None` when the step is used; otherwise why not.
    pub rejection: Option<StepRejection>,
}

impl DetectedStep {
    /// True when the step is used for prediction.
    pub fn is_usable(&self) -> bool {
        self.rejection.is_none()
    }
}

/// A uniformly sampled signal on a log's clock.
#[derive(Debug, Clone, Copy)]
pub struct Sampled<'a> {
    /// The samples.
    pub values: &'a [f64],
    /// Time of the first sample, s.
    pub start_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
}

impl Sampled<'_> {
    fn time(&self, i: f64) -> f64 {
        self.start_s + i / self.rate_hz
    }

    fn index_at(&self, t_s: f64) -> f64 {
        (t_s - self.start_s) * self.rate_hz
    }

    fn end_s(&self) -> f64 {
        self.time(self.values.len().saturating_sub(1) as f64)
    }

    /// The samples from index `first` to index `last` (fractional indices already rounded by
    /// the caller), clipped to the signal; empty when they do not overlap it.
    fn samples(&self, first: f64, last: f64) -> &[f64] {
        let n = self.values.len();
        let a = first.max(0.0) as usize;
        let b = (last.max(-1.0) + 1.0).min(n as f64) as usize;
        &self.values[a.min(b)..b]
    }

    /// The samples at times within `[from_s, to_s]`.
    fn within(&self, from_s: f64, to_s: f64) -> &[f64] {
        self.samples(self.index_at(from_s).ceil(), self.index_at(to_s).floor())
    }

    fn median_over(&self, from_s: f64, to_s: f64) -> Option<f64> {
        let mut v = self.within(from_s, to_s).to_vec();
        if v.is_empty() {
            return None;
        }
        let mid = v.len() / 2;
        v.select_nth_unstable_by(mid, f64::total_cmp);
        Some(v[mid])
    }

    /// The largest sample of those around `[from_s, to_s]` (the samples just outside included).
    fn max_over(&self, from_s: f64, to_s: f64) -> f64 {
        self.samples(self.index_at(from_s).floor(), self.index_at(to_s).ceil())
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn time_above(&self, from_s: f64, to_s: f64, level: f64) -> f64 {
        let count = self
            .within(from_s, to_s)
            .iter()
            .filter(|&&v| v >= level)
            .count();
        count as f64 / self.rate_hz
    }

    /// The value at `t_s` by cubic (Catmull–Rom) interpolation; clamped at the ends.
    pub fn at(&self, t_s: f64) -> f64 {
        let x = self.values;
        let n = x.len();
        if n == 0 {
            return f64::NAN;
        }
        let pos = self.index_at(t_s).clamp(0.0, (n - 1) as f64);
        let i = (pos.floor() as usize).min(n.saturating_sub(2));
        let u = pos - i as f64;
        let get = |k: isize| x[k.clamp(0, n as isize - 1) as usize];
        let i = i as isize;
        let (p0, p1, p2, p3) = (get(i - 1), get(i), get(i + 1), get(i + 2));
        p1 + 0.5
            * u
            * (p2 - p0
                + u * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + u * (3.0 * (p1 - p2) + p3 - p0)))
    }

    /// The signal on `grid`, for a window starting at `window_start_s` (the grid's first point
    /// is dropped, as in training).
    pub fn on_grid(&self, window_start_s: f64, grid: &Grid) -> Vec<f64> {
        grid.times_s()
            .into_iter()
            .map(|t| self.at(window_start_s + t))
            .collect()
    }
}

/// Find the steps of a log from its (filtered) pump pressure, place the windows of `grid` on them
/// and judge each. `phi` (the filtered swash angle, rad) is checked against `full_stroke_rad`
/// when given.
///
/// Steps are found by hysteresis between the log's low and high pressure levels (5th and 95th
/// percentiles): a rising step when the pressure climbs above 60 % of the way up, a falling one
/// when it drops below 40 %. Each step's onset then follows the module's rule.
pub fn detect_steps(
    ps: Sampled<'_>,
    phi: Option<Sampled<'_>>,
    full_stroke_rad: f64,
    grid: &Grid,
    config: &StepDetectionConfig,
) -> Vec<DetectedStep> {
    let x = ps.values;
    if x.len() < 4 || !(ps.rate_hz > 0.0) {
        return Vec::new();
    }
    let (lo, hi) = percentiles(x, 0.05, 0.95);
    let span = hi - lo;
    if !(span >= config.min_step_pa) {
        return Vec::new();
    }
    let (up, down) = (lo + 0.6 * span, lo + 0.4 * span);
    let mut high = x[0] > lo + 0.5 * span;
    let mut crossings: Vec<(usize, StepDirection)> = Vec::new();
    for (i, &v) in x.iter().enumerate() {
        if !high && v > up {
            high = true;
            crossings.push((i, StepDirection::Rising));
        } else if high && v < down {
            high = false;
            crossings.push((i, StepDirection::Falling));
        }
    }

    let pre_s = grid.t_step_s;
    let window_s = grid.t_end_s;
    let settle_s = 0.05f64.min(window_s - pre_s);
    let crossing_time = |k: usize| ps.time(crossings[k].0 as f64);
    (0..crossings.len())
        .map(|k| {
            let (i, direction) = crossings[k];
            let t_cross = ps.time(i as f64);
            let mut step = DetectedStep {
                number: k + 1,
                direction,
                onset_s: t_cross,
                levels: Levels {
                    before_pa: f64::NAN,
                    after_pa: f64::NAN,
                },
                window_start_s: t_cross - pre_s,
                window_end_s: t_cross - pre_s + window_s,
                stop_contact_s: 0.0,
                rejection: None,
            };
            // Rough levels around the crossing, then the onset; then the levels over the
            // window's own flat parts and the onset again. Level windows stop short of the
            // neighbouring steps.
            let prev_s = if k > 0 {
                crossing_time(k - 1)
            } else {
                f64::NEG_INFINITY
            };
            let next_s = crossings
                .get(k + 1)
                .map_or(f64::INFINITY, |&(j, _)| ps.time(j as f64));
            let level_before = |from: f64, to: f64| {
                ps.median_over(from.max(prev_s + 0.005), to)
                    // Near the log's start (or a close previous step) the 10 ms before `to`.
                    .or_else(|| ps.median_over(to - 0.01, to))
                    .or_else(|| ps.median_over(ps.start_s, ps.start_s + 0.01))
            };
            let level_after = |from: f64, to: f64| {
                let to = to.min(next_s - 0.06).min(ps.end_s());
                ps.median_over(from.min(to - 0.01).max(t_cross + 0.03), to)
            };
            let find_onset = |levels: Levels, from_s: f64| {
                let from = ps.index_at(from_s).max(0.0) as usize;
                let to = (i + 1).min(x.len());
                onset_time_s(
                    x.get(from..to)?,
                    ps.time(from as f64),
                    1.0 / ps.rate_hz,
                    levels,
                    config.onset_fraction,
                )
                .map(|t| (t, levels))
            };
            let rough = level_before(t_cross - 2.0 * pre_s - 0.06, t_cross - 0.06)
                .zip(level_after(
                    t_cross + window_s - pre_s - settle_s,
                    t_cross + window_s - pre_s,
                ))
                .map(|(before_pa, after_pa)| Levels {
                    before_pa,
                    after_pa,
                });
            let onset = rough.and_then(|levels| find_onset(levels, prev_s.max(t_cross - window_s)));
            let refined = onset.and_then(|(t0, rough)| {
                let levels = Levels {
                    before_pa: level_before(t0 - pre_s, t0 - 0.005).unwrap_or(rough.before_pa),
                    after_pa: level_after(t0 - pre_s + window_s - settle_s, t0 - pre_s + window_s)
                        .unwrap_or(rough.after_pa),
                };
                find_onset(levels, prev_s.max(t0 - pre_s))
            });
            let Some((onset_s, levels)) = refined.or(onset) else {
                step.rejection = Some(StepRejection::NoOnset);
                return step;
            };
            step.onset_s = onset_s;
            step.levels = levels;
            step.window_start_s = onset_s - pre_s;
            step.window_end_s = onset_s - pre_s + window_s;
            if let Some(phi) = phi {
                step.stop_contact_s = phi.time_above(
                    step.window_start_s,
                    step.window_end_s,
                    full_stroke_rad - config.saturation_margin_rad,
                );
            }
            step.rejection = judge(
                &step,
                k,
                &crossing_time,
                crossings.len(),
                ps,
                phi,
                full_stroke_rad,
                config,
            );
            step
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn judge(
    step: &DetectedStep,
    k: usize,
    crossing_time: &dyn Fn(usize) -> f64,
    n_crossings: usize,
    ps: Sampled<'_>,
    phi: Option<Sampled<'_>>,
    full_stroke_rad: f64,
    config: &StepDetectionConfig,
) -> Option<StepRejection> {
    let height = step.levels.height().abs();
    if height < config.min_step_pa {
        return Some(StepRejection::TooSmall {
            height_pa: height,
            min_pa: config.min_step_pa,
        });
    }
    if step.window_start_s < ps.start_s {
        return Some(StepRejection::CutOffAtStart {
            window_start_s: step.window_start_s,
            log_start_s: ps.start_s,
        });
    }
    if step.window_end_s > ps.end_s() {
        return Some(StepRejection::CutOffAtEnd {
            window_end_s: step.window_end_s,
            log_end_s: ps.end_s(),
        });
    }
    if k > 0 {
        let gap_s = step.window_start_s - crossing_time(k - 1);
        if gap_s < config.min_quiet_s {
            return Some(StepRejection::TooSoonAfterPrevious {
                gap_s,
                needed_s: config.min_quiet_s,
            });
        }
    }
    if k + 1 < n_crossings && crossing_time(k + 1) < step.window_end_s {
        return Some(StepRejection::InterruptedByNext {
            next_s: crossing_time(k + 1),
            window_end_s: step.window_end_s,
        });
    }
    if let Some(phi) = phi {
        let at_stop = full_stroke_rad - config.saturation_margin_rad;
        let settled = phi
            .median_over(step.window_end_s - 0.05, step.window_end_s)
            .unwrap_or(f64::NEG_INFINITY);
        if step.stop_contact_s > config.max_stop_contact_s || settled >= at_stop {
            return Some(StepRejection::Saturated {
                contact_s: step.stop_contact_s,
                peak_phi_rad: phi.max_over(step.window_start_s, step.window_end_s),
                limit_rad: full_stroke_rad,
            });
        }
    }
    if step.direction == StepDirection::Falling && !config.use_falling {
        return Some(StepRejection::Falling);
    }
    None
}

/// The `p`- and `q`-quantiles of `x` (from at most ~100 000 evenly spaced samples).
fn percentiles(x: &[f64], p: f64, q: f64) -> (f64, f64) {
    let stride = (x.len() / 100_000).max(1);
    let mut v: Vec<f64> = x.iter().step_by(stride).copied().collect();
    v.sort_by(f64::total_cmp);
    let at = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    (at(p), at(q))
}
