//! The health of one pump from its history of case-drain-flow estimates: where the latest
//! estimate stands against the pump's warning level and limit ([`HealthLimits`], [`Status`]), a
//! robust trend through the history ([`theil_sen`]: the Theil–Sen line with Sen's
//! distribution-free interval for its slope), and when that line reaches each level
//! ([`health`], [`PumpHealth`]).
//!
//! Times are seconds on any epoch (the server uses Unix seconds); flows are case-drain flows at
//! the limits' reference pressure, m³/s; slopes are m³/s per second.

use serde::{Deserialize, Serialize};

/// The fewest observations a trend is fitted to.
const MIN_POINTS: usize = 3;

/// Case-drain limits of a pump at a reference pressure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HealthLimits {
    /// Pump pressure at which the flows below are stated, Pa.
    pub reference_pressure_pa: f64,
    /// Case-drain flow from which the pump is watched more closely, m³/s.
    pub warning_m3_s: f64,
    /// Case-drain flow from which the pump is due for overhaul or replacement, m³/s.
    pub limit_m3_s: f64,
}

impl HealthLimits {
    /// Check the limits: a positive finite reference pressure, and finite flows with
    /// `0 < warning_m3_s < limit_m3_s`. The error names the first field found wrong, in the
    /// order reference pressure, warning, limit; a warning not below the limit is reported
    /// against `warning_m3_s`.
    pub fn validate(&self) -> Result<(), FleetError> {
        let bad = |field, reason: String| Err(FleetError::BadLimits { field, reason });
        if !(self.reference_pressure_pa.is_finite() && self.reference_pressure_pa > 0.0) {
            return bad(
                "reference_pressure_pa",
                format!(
                    "must be a positive pressure (got {} Pa)",
                    self.reference_pressure_pa
                ),
            );
        }
        if !(self.warning_m3_s.is_finite() && self.warning_m3_s > 0.0) {
            return bad(
                "warning_m3_s",
                format!("must be a positive flow (got {} m³/s)", self.warning_m3_s),
            );
        }
        if !(self.limit_m3_s.is_finite() && self.limit_m3_s > 0.0) {
            return bad(
                "limit_m3_s",
                format!("must be a positive flow (got {} m³/s)", self.limit_m3_s),
            );
        }
        if !(self.warning_m3_s < self.limit_m3_s) {
            return bad(
                "warning_m3_s",
                format!(
                    "must be below the limit of {} m³/s (got {} m³/s)",
                    self.limit_m3_s, self.warning_m3_s
                ),
            );
        }
        Ok(())
    }

    /// Where a case-drain flow at the reference pressure (m³/s) stands: [`Status::Below`] if
    /// `q < warning`, [`Status::Warning`] if `warning <= q < limit`, [`Status::Beyond`] if
    /// `q >= limit`. A NaN flow (which [`health`] never passes) is beyond, the conservative side.
    pub fn status(&self, case_drain_m3_s: f64) -> Status {
        if case_drain_m3_s < self.warning_m3_s {
            Status::Below
        } else if case_drain_m3_s < self.limit_m3_s {
            Status::Warning
        } else {
            Status::Beyond
        }
    }
}

/// Where a pump's case-drain flow stands against its [`HealthLimits`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Below the warning level.
    Below,
    /// At or above the warning level, below the limit.
    Warning,
    /// At or beyond the limit.
    Beyond,
}

impl Status {
    /// Words for a person: "below warning level", "warning", "beyond limit".
    pub fn label(self) -> &'static str {
        match self {
            Self::Below => "below warning level",
            Self::Warning => "warning",
            Self::Beyond => "beyond limit",
        }
    }

    /// The machine name, as serialised: "below", "warning", "beyond".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Below => "below",
            Self::Warning => "warning",
            Self::Beyond => "beyond",
        }
    }
}

/// One estimate: time in seconds (any epoch, the server uses Unix seconds) and the case-drain
/// flow at the reference pressure, m³/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// When the estimate was made (the test's time), s.
    pub t_s: f64,
    /// Case-drain flow at the limits' reference pressure, m³/s.
    pub case_drain_m3_s: f64,
}

/// Which way a [`Trend`] goes, judged by its slope's interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// The whole interval of the slope is above zero.
    Rising,
    /// The interval contains zero.
    Steady,
    /// The whole interval is below zero.
    Falling,
}

/// Theil–Sen line through the observations: `y = intercept + slope·t`, with Sen's (1968)
/// distribution-free confidence interval for the slope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trend {
    /// Number of observations the line was fitted to.
    pub points: usize,
    /// The median of the pairwise slopes `(y_j − y_i)/(t_j − t_i)` (pairs with equal times
    /// skipped), m³/s per s.
    pub slope_m3_s_per_s: f64,
    /// Lower end of the slope's interval at [`Trend::level`], m³/s per s.
    pub slope_low_m3_s_per_s: f64,
    /// Upper end of the slope's interval, m³/s per s.
    pub slope_high_m3_s_per_s: f64,
    /// Nominal two-sided coverage of the interval, in (0, 1).
    pub level: f64,
    /// The median of `y_i − slope·t_i`: the line's flow at `t = 0` s, m³/s.
    pub intercept_m3_s: f64,
    /// Rising if the interval's lower end is above zero, falling if its upper end is below
    /// zero, else steady.
    pub direction: Direction,
}

impl Trend {
    /// The line's case-drain flow at time `t_s` (s), m³/s.
    pub fn at(&self, t_s: f64) -> f64 {
        self.intercept_m3_s + self.slope_m3_s_per_s * t_s
    }

    /// The time (s) at which the line reaches `flow_m3_s` (m³/s), which may lie before the
    /// observations; None when the slope is not positive, or the slope or the time is not
    /// finite.
    pub fn time_to_reach(&self, flow_m3_s: f64) -> Option<f64> {
        let slope = self.slope_m3_s_per_s;
        if !(slope > 0.0 && slope.is_finite()) {
            return None;
        }
        let t = (flow_m3_s - self.intercept_m3_s) / slope;
        t.is_finite().then_some(t)
    }
}

/// Fit the Theil–Sen line through `obs` (in any order), with Sen's interval for the slope at
/// two-sided coverage `level`, in (0, 1).
///
/// The slope is the median of the `N` finite pairwise slopes (pairs at equal times skipped).
/// The interval inverts Kendall's S: with `C = z_{(1+level)/2}·√Var S`, `M1 = (N − C)/2` and
/// `M2 = (N + C)/2`, its ends are the `M1`-th and the `(M2 + 1)`-th of the ascending slopes
/// (1-based ranks, rounded to the nearest and clamped to `[1, N]`). `Var S` is
/// `n(n−1)(2n+5)/18` with Kendall's corrections for ties: tied flows, and also tied times,
/// which only matter when two observations share a time (the exact permutation variance of S;
/// with distinct times it is the usual Mann–Kendall tied-value form).
///
/// Needs at least 3 observations at 2 or more distinct times, all finite. O(n² log n) time,
/// one allocation (of n(n−1)/2 values).
pub fn theil_sen(obs: &[Observation], level: f64) -> Result<Trend, FleetError> {
    check_level(level)?;
    check_observations(obs)?;
    let n = obs.len();
    if n < MIN_POINTS {
        return Err(FleetError::TooFewPoints {
            got: n,
            needed: MIN_POINTS,
        });
    }
    // One buffer, reused: times, then flows (for their ties), then slopes, then residuals.
    let mut buf: Vec<f64> = Vec::with_capacity((n * (n - 1) / 2).max(n));
    buf.extend(obs.iter().map(|o| o.t_s));
    let t_ties = Ties::of(&mut buf);
    if t_ties.distinct < 2 {
        return Err(FleetError::TooFewPoints {
            got: t_ties.distinct,
            needed: 2,
        });
    }
    buf.clear();
    buf.extend(obs.iter().map(|o| o.case_drain_m3_s));
    let y_ties = Ties::of(&mut buf);

    buf.clear();
    for (i, a) in obs.iter().enumerate() {
        for b in &obs[i + 1..] {
            if b.t_s != a.t_s {
                let s = (b.case_drain_m3_s - a.case_drain_m3_s) / (b.t_s - a.t_s);
                if s.is_finite() {
                    buf.push(s);
                }
            }
        }
    }
    if buf.is_empty() {
        // Every slope overflowed.
        return Err(FleetError::TooFewPoints { got: 0, needed: 1 });
    }
    buf.sort_unstable_by(f64::total_cmp);
    let slope = median_of_sorted(&buf);
    let pairs = buf.len() as f64;
    let z = -normal_quantile(0.5 * (1.0 - level));
    let c = z * kendall_variance(n, &t_ties, &y_ties).sqrt();
    let at_rank = |rank: f64| buf[rank.round().clamp(1.0, pairs) as usize - 1];
    let slope_low = at_rank(0.5 * (pairs - c));
    let slope_high = at_rank(0.5 * (pairs + c) + 1.0);

    buf.clear();
    buf.extend(obs.iter().map(|o| o.case_drain_m3_s - slope * o.t_s));
    buf.sort_unstable_by(f64::total_cmp);
    let intercept = median_of_sorted(&buf);

    let direction = if slope_low > 0.0 {
        Direction::Rising
    } else if slope_high < 0.0 {
        Direction::Falling
    } else {
        Direction::Steady
    };
    Ok(Trend {
        points: n,
        slope_m3_s_per_s: slope,
        slope_low_m3_s_per_s: slope_low,
        slope_high_m3_s_per_s: slope_high,
        level,
        intercept_m3_s: intercept,
        direction,
    })
}

/// Everything the fleet view shows of one pump.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PumpHealth {
    /// Number of observations given.
    pub observations: usize,
    /// The observation with the largest time (of several at that time, the last given); None
    /// without observations.
    pub latest: Option<Observation>,
    /// Status of the latest observation; None without observations.
    pub status: Option<Status>,
    /// The Theil–Sen trend; None with fewer than 3 observations or all at one time.
    pub trend: Option<Trend>,
    /// When the trend line reaches the limit, s (same epoch as the observations). Only when
    /// there is a trend with a positive slope and the latest observation is not beyond the
    /// limit. A line that reached the limit before the latest observation's time gives that
    /// time: the pump is due now.
    pub projected_limit_t_s: Option<f64>,
    /// When the trend line reaches the warning level, s, by the same rule; only when the
    /// latest observation is below the warning level.
    pub projected_warning_t_s: Option<f64>,
}

/// The health of one pump from its observations (in any order): the latest's status against
/// `limits`, the Theil–Sen trend with its slope's interval at `level` (in (0, 1)), and the
/// projected times of reaching the warning level and the limit (see [`PumpHealth`]).
///
/// Errors: unusable limits ([`HealthLimits::validate`]), a level outside (0, 1), an
/// observation with a non-finite time or flow (naming its index). Too few observations for a
/// trend are not an error: the trend and the projections are then None.
pub fn health(
    obs: &[Observation],
    limits: &HealthLimits,
    level: f64,
) -> Result<PumpHealth, FleetError> {
    limits.validate()?;
    check_level(level)?;
    check_observations(obs)?;
    let latest = obs
        .iter()
        .copied()
        .reduce(|a, b| if b.t_s >= a.t_s { b } else { a });
    let status = latest.map(|o| limits.status(o.case_drain_m3_s));
    let trend = match theil_sen(obs, level) {
        Ok(trend) => Some(trend),
        Err(FleetError::TooFewPoints { .. }) => None,
        Err(e) => return Err(e),
    };
    let project = |flow_m3_s: f64, applies: bool| -> Option<f64> {
        let (trend, latest) = (trend?, latest?);
        if !(applies && trend.slope_m3_s_per_s > 0.0) {
            return None;
        }
        trend.time_to_reach(flow_m3_s).map(|t| t.max(latest.t_s))
    };
    Ok(PumpHealth {
        observations: obs.len(),
        latest,
        status,
        trend,
        projected_limit_t_s: project(
            limits.limit_m3_s,
            matches!(status, Some(Status::Below | Status::Warning)),
        ),
        projected_warning_t_s: project(limits.warning_m3_s, status == Some(Status::Below)),
    })
}

/// Limits, observations or a level that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FleetError {
    /// A field of the [`HealthLimits`] is out of range.
    #[error("health limit `{field}` {reason}")]
    BadLimits {
        /// The field's name, as serialised.
        field: &'static str,
        /// What is wrong, with the value and its unit.
        reason: String,
    },
    /// An observation has a non-finite time or flow.
    #[error("observation {index}: {reason}")]
    BadObservation {
        /// Its index in the slice given (0-based).
        index: usize,
        /// What is wrong, with the value.
        reason: String,
    },
    /// Too few points for a trend.
    #[error(
        "too few points for a trend: got {got}, needed {needed} (a trend needs 3 observations at 2 or more distinct times)"
    )]
    TooFewPoints {
        /// How many there are: observations (when fewer than 3), else distinct times (when all
        /// share one), else finite pairwise slopes (0, when every one overflows).
        got: usize,
        /// How many are needed of that kind: 3, 2 or 1.
        needed: usize,
    },
    /// The confidence level is not in (0, 1).
    #[error("the confidence level must lie strictly between 0 and 1 (got {level})")]
    BadLevel {
        /// The level given.
        level: f64,
    },
}

fn check_level(level: f64) -> Result<(), FleetError> {
    if level > 0.0 && level < 1.0 {
        Ok(())
    } else {
        Err(FleetError::BadLevel { level })
    }
}

fn check_observations(obs: &[Observation]) -> Result<(), FleetError> {
    for (index, o) in obs.iter().enumerate() {
        let reason = if !o.t_s.is_finite() {
            format!("time t_s must be finite (got {} s)", o.t_s)
        } else if !o.case_drain_m3_s.is_finite() {
            format!(
                "case_drain_m3_s must be finite (got {} m³/s)",
                o.case_drain_m3_s
            )
        } else {
            continue;
        };
        return Err(FleetError::BadObservation { index, reason });
    }
    Ok(())
}

/// The median of sorted, non-empty values.
fn median_of_sorted(v: &[f64]) -> f64 {
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The tie groups of one variable, as Kendall's variance of S needs them: for groups of sizes
/// `u`, the sums of `u(u−1)`, `u(u−1)(u−2)` and `u(u−1)(2u+5)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ties {
    /// Number of distinct values.
    distinct: usize,
    /// Σ u(u−1).
    pairs: f64,
    /// Σ u(u−1)(u−2).
    triples: f64,
    /// Σ u(u−1)(2u+5).
    variance: f64,
}

impl Ties {
    /// The ties of finite `values` (sorted in place).
    fn of(values: &mut [f64]) -> Self {
        values.sort_unstable_by(f64::total_cmp);
        let mut ties = Self {
            distinct: 0,
            pairs: 0.0,
            triples: 0.0,
            variance: 0.0,
        };
        let mut rest = values;
        while let Some((&first, _)) = rest.split_first() {
            let run = rest.iter().take_while(|&&v| v == first).count();
            let u = run as f64;
            ties.distinct += 1;
            ties.pairs += u * (u - 1.0);
            ties.triples += u * (u - 1.0) * (u - 2.0);
            ties.variance += u * (u - 1.0) * (2.0 * u + 5.0);
            rest = &mut rest[run..];
        }
        ties
    }
}

/// The variance of Kendall's S for `n` >= 3 pairs `(t, y)` under independence, with ties in
/// both (Kendall, *Rank Correlation Methods*, 1970, eq. 4.4); without ties `n(n−1)(2n+5)/18`.
fn kendall_variance(n: usize, t: &Ties, y: &Ties) -> f64 {
    let n = n as f64;
    let var = (n * (n - 1.0) * (2.0 * n + 5.0) - t.variance - y.variance) / 18.0
        + t.triples * y.triples / (9.0 * n * (n - 1.0) * (n - 2.0))
        + t.pairs * y.pairs / (2.0 * n * (n - 1.0));
    var.max(0.0)
}

/// The standard normal quantile Φ⁻¹(p): Acklam's rational approximation (relative error below
/// 1.15e-9) refined by one Halley step on [`erfc`], to about 1e-15. ±∞ at 0 and 1, NaN outside
/// [0, 1].
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.38357751867269e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    const P_LOW: f64 = 0.02425;
    if !(p > 0.0 && p < 1.0) {
        return if p == 0.0 {
            f64::NEG_INFINITY
        } else if p == 1.0 {
            f64::INFINITY
        } else {
            f64::NAN
        };
    }
    if p > 0.5 {
        // 1 − p is exact here; the lower half keeps the refinement's relative accuracy.
        return -normal_quantile(1.0 - p);
    }
    let x = if p < P_LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // Halley: e = Φ(x) − p, u = e/φ(x).
    let e = 0.5 * erfc(-x / std::f64::consts::SQRT_2) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    x - u / (1.0 + 0.5 * x * u)
}

/// The complementary error function: `1 − erf(x)` from erf's series
/// `erf x = (2/√π)·e^{−x²}·Σ 2ⁿx^{2n+1}/(1·3·…·(2n+1))` (positive terms) below 2.5, the
/// continued fraction `erfc x = e^{−x²}/√π · 1/(x + ½/(x + 1/(x + 3⁄2/(x + …))))` (modified
/// Lentz) from 2.5, and `2 − erfc(−x)` for negative x. Absolute error about 1e-16, relative
/// error below 2e-12.
fn erfc(x: f64) -> f64 {
    use std::f64::consts::FRAC_2_SQRT_PI;
    if x.is_nan() {
        return f64::NAN;
    }
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 2.5 {
        let x2 = x * x;
        let (mut term, mut sum) = (x, x);
        for n in 1..200 {
            term *= 2.0 * x2 / f64::from(2 * n + 1);
            sum += term;
            if term <= 0.1 * f64::EPSILON * sum {
                break;
            }
        }
        return 1.0 - FRAC_2_SQRT_PI * (-x2).exp() * sum;
    }
    // Every partial numerator and denominator is positive: no zero guards needed.
    let (mut f, mut c, mut d) = (x, x, 0.0);
    for k in 1..500 {
        let a = 0.5 * f64::from(k);
        d = 1.0 / (x + a * d);
        c = x + a / c;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() <= f64::EPSILON {
            break;
        }
    }
    0.5 * FRAC_2_SQRT_PI * (-x * x).exp() / f
}

#[cfg(test)]
mod tests {
    use super::*;

    const DAY_S: f64 = 86_400.0;

    fn obs(points: &[(f64, f64)]) -> Vec<Observation> {
        points
            .iter()
            .map(|&(t_s, case_drain_m3_s)| Observation {
                t_s,
                case_drain_m3_s,
            })
            .collect()
    }

    /// Knuth's MMIX LCG: uniforms in [0, 1) and roughly normal deviates (Irwin–Hall, 12 terms).
    struct Lcg(u64);

    impl Lcg {
        fn uniform(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }

        fn normal(&mut self) -> f64 {
            (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
        }
    }

    /// `n` daily estimates of `y0 + slope·t` plus normal noise of standard deviation `sigma`.
    fn noisy_line(rng: &mut Lcg, n: usize, y0: f64, slope: f64, sigma: f64) -> Vec<Observation> {
        (0..n)
            .map(|i| {
                let t_s = 1.7e9 + i as f64 * DAY_S;
                Observation {
                    t_s,
                    case_drain_m3_s: y0 + slope * (t_s - 1.7e9) + sigma * rng.normal(),
                }
            })
            .collect()
    }

    fn least_squares_slope(obs: &[Observation]) -> f64 {
        let n = obs.len() as f64;
        let tm = obs.iter().map(|o| o.t_s).sum::<f64>() / n;
        let ym = obs.iter().map(|o| o.case_drain_m3_s).sum::<f64>() / n;
        let sty: f64 = obs
            .iter()
            .map(|o| (o.t_s - tm) * (o.case_drain_m3_s - ym))
            .sum();
        let stt: f64 = obs.iter().map(|o| (o.t_s - tm).powi(2)).sum();
        sty / stt
    }

    fn limits() -> HealthLimits {
        HealthLimits {
            reference_pressure_pa: 19.3e6,
            warning_m3_s: 1.5e-4,
            limit_m3_s: 2.0e-4,
        }
    }

    #[test]
    fn erfc_matches_known_values() {
        // Python's math.erfc.
        let cases = [
            (0.0, 1.0),
            (0.5, 0.4795001221869535),
            (1.0, 0.15729920705028513),
            (2.0, 0.004677734981047265),
            (2.4, 0.0006885138966450789),
            (2.5, 0.0004069520174449589),
            (3.0, 2.2090496998585438e-05),
            (5.0, 1.5374597944280351e-12),
            (10.0, 2.088487583762545e-45),
            (-1.0, 1.842700792949715),
        ];
        for (x, want) in cases {
            let got = erfc(x);
            assert!(
                ((got - want) / want).abs() < 2e-12,
                "erfc({x}) = {got}, want {want}"
            );
        }
    }

    #[test]
    fn the_normal_quantile_matches_known_values() {
        // The brief's values (9 decimals), then more digits (R's qnorm).
        for (p, want) in [
            (0.975, 1.959963985),
            (0.95, 1.644853627),
            (0.995, 2.575829304),
        ] {
            assert!((normal_quantile(p) - want).abs() < 1e-8, "{p}");
        }
        for (p, want) in [
            (0.5, 0.0),
            (0.75, 0.6744897501960817),
            (0.9, 1.2815515655446004),
            (0.95, 1.6448536269514722),
            (0.975, 1.959963984540054),
            (0.99, 2.3263478740408408),
            (0.995, 2.5758293035489004),
            (0.999, 3.090232306167813),
            (0.01, -2.3263478740408408),
            (1e-10, -6.361340902404056),
        ] {
            let got = normal_quantile(p);
            assert!((got - want).abs() < 1e-12, "Φ⁻¹({p}) = {got}, want {want}");
        }
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(normal_quantile(1.0), f64::INFINITY);
        assert!(normal_quantile(1.5).is_nan());
    }

    #[test]
    fn an_exact_line_gives_its_slope_and_intercept_exactly_and_a_zero_width_interval() {
        // Dyadic numbers at Unix-like times, so every step is exact: 2⁻⁴⁰ m³/s per s.
        let slope = 2f64.powi(-40);
        let intercept = 2f64.powi(-14);
        let points: Vec<_> = (0..8)
            .map(|k| {
                let t = 2f64.powi(30) + f64::from(k) * 2f64.powi(16);
                (t, intercept + slope * t)
            })
            .collect();
        let mut points = obs(&points);
        points.reverse(); // order does not matter
        for level in [0.5, 0.95, 0.999] {
            let trend = theil_sen(&points, level).unwrap();
            assert_eq!(trend.points, 8);
            assert_eq!(trend.slope_m3_s_per_s, slope);
            assert_eq!(trend.slope_low_m3_s_per_s, slope);
            assert_eq!(trend.slope_high_m3_s_per_s, slope);
            assert_eq!(trend.intercept_m3_s, intercept);
            assert_eq!(trend.level, level);
            assert_eq!(trend.direction, Direction::Rising);
            assert_eq!(trend.at(2f64.powi(30)), intercept + slope * 2f64.powi(30));
        }
    }

    #[test]
    fn pairs_at_equal_times_are_skipped() {
        // A repeated time on an exact line: the skipped pair would divide by zero.
        let points = obs(&[(0.0, 1.0), (1.0, 1.5), (1.0, 1.5), (2.0, 2.0), (4.0, 3.0)]);
        let trend = theil_sen(&points, 0.9).unwrap();
        assert_eq!(trend.slope_m3_s_per_s, 0.5);
        assert_eq!(trend.intercept_m3_s, 1.0);
        assert_eq!(trend.slope_low_m3_s_per_s, 0.5);
        assert_eq!(trend.slope_high_m3_s_per_s, 0.5);
    }

    #[test]
    fn four_points_by_hand() {
        // t = 0, 1, 2, 3; y = 0, 1, 4, 3. The 6 slopes: (0,1) 1, (0,2) 2, (0,3) 1, (1,2) 3,
        // (1,3) 1, (2,3) −1; sorted −1, 1, 1, 1, 2, 3: median 1. Residuals y − t: 0, 0, 2, 0:
        // median 0.
        let points = obs(&[(0.0, 0.0), (1.0, 1.0), (2.0, 4.0), (3.0, 3.0)]);
        // Var S = 4·3·13/18 = 26/3 (no ties). At level 0.5: C = 0.67449·√(26/3) = 1.98562,
        // M1 = (6 − C)/2 = 2.007 → rank 2 → 1; M2 + 1 = (6 + C)/2 + 1 = 4.993 → rank 5 → 2.
        let trend = theil_sen(&points, 0.5).unwrap();
        assert_eq!(trend.slope_m3_s_per_s, 1.0);
        assert_eq!(trend.intercept_m3_s, 0.0);
        assert_eq!(trend.slope_low_m3_s_per_s, 1.0);
        assert_eq!(trend.slope_high_m3_s_per_s, 2.0);
        assert_eq!(trend.direction, Direction::Rising);
        // At level 0.9: C = 1.64485·2.94392 = 4.842, M1 = 0.579 → rank 1 → −1;
        // M2 + 1 = 6.421 → rank 6 → 3.
        let trend = theil_sen(&points, 0.9).unwrap();
        assert_eq!(trend.slope_low_m3_s_per_s, -1.0);
        assert_eq!(trend.slope_high_m3_s_per_s, 3.0);
        assert_eq!(trend.direction, Direction::Steady);
    }

    #[test]
    fn kendalls_variance_is_the_permutation_variance_with_ties() {
        // Without ties: n(n−1)(2n+5)/18.
        let mut distinct = [3.0, 1.0, 2.0, 4.0];
        let none = Ties::of(&mut distinct);
        assert_eq!(none.distinct, 4);
        assert!((kendall_variance(4, &none, &none) - 26.0 / 3.0).abs() < 1e-12);
        // Tied flows only (the Mann–Kendall form): (156 − 2·1·9)/18.
        let mut tied = [1.0, 2.0, 2.0, 3.0];
        let one_pair = Ties::of(&mut tied);
        assert_eq!(one_pair.distinct, 3);
        assert!((kendall_variance(4, &none, &one_pair) - 138.0 / 18.0).abs() < 1e-12);

        // Ties in both: the mean of S² over every permutation of the flows.
        let t = [0.0, 0.0, 1.0, 2.0, 2.0, 2.0];
        let y = [5.0, 5.0, 7.0, 7.0, 8.0, 9.0];
        let sign = |x: f64| f64::from(u8::from(x > 0.0)) - f64::from(u8::from(x < 0.0));
        let s = |y: &[f64]| -> f64 {
            let mut s = 0.0;
            for i in 0..t.len() {
                for j in i + 1..t.len() {
                    s += sign(t[j] - t[i]) * sign(y[j] - y[i]);
                }
            }
            s
        };
        // Heap's algorithm.
        let (mut perm, mut counters) = (y, [0usize; 6]);
        let (mut sum_sq, mut count) = (s(&perm).powi(2), 1.0);
        let mut i = 1;
        while i < perm.len() {
            if counters[i] < i {
                perm.swap(if i % 2 == 0 { 0 } else { counters[i] }, i);
                sum_sq += s(&perm).powi(2);
                count += 1.0;
                counters[i] += 1;
                i = 1;
            } else {
                counters[i] = 0;
                i += 1;
            }
        }
        assert_eq!(count, 720.0);
        let (mut tc, mut yc) = (t, y);
        let var = kendall_variance(6, &Ties::of(&mut tc), &Ties::of(&mut yc));
        assert!(
            (var - sum_sq / count).abs() < 1e-9,
            "{var} vs {}",
            sum_sq / count
        );
    }

    #[test]
    fn one_wild_outlier_barely_moves_the_slope_but_moves_least_squares() {
        let slope = 1e-11;
        let mut points: Vec<_> = (0..10)
            .map(|i| {
                let t_s = 1.7e9 + f64::from(i) * DAY_S;
                Observation {
                    t_s,
                    case_drain_m3_s: 1e-4 + slope * (t_s - 1.7e9),
                }
            })
            .collect();
        points[7].case_drain_m3_s *= 10.0;
        let trend = theil_sen(&points, 0.95).unwrap();
        let ts_error = (trend.slope_m3_s_per_s - slope).abs() / slope;
        let ls_error = (least_squares_slope(&points) - slope).abs() / slope;
        assert!(ts_error < 1e-6, "Theil–Sen off by {ts_error}");
        assert!(ls_error > 10.0, "least squares off by only {ls_error}");
        // The line still passes through the clean points.
        assert!((trend.at(points[3].t_s) - points[3].case_drain_m3_s).abs() < 1e-12);
    }

    #[test]
    fn the_interval_covers_the_true_slope_and_widens_with_the_level() {
        let slope = 1e-11;
        let mut rng = Lcg(20_240_601);
        let replicates = 400;
        let mut covered = 0;
        for _ in 0..replicates {
            let points = noisy_line(&mut rng, 20, 1e-4, slope, 2e-6);
            let trend = theil_sen(&points, 0.95).unwrap();
            if (trend.slope_low_m3_s_per_s..=trend.slope_high_m3_s_per_s).contains(&slope) {
                covered += 1;
            }
        }
        let coverage = f64::from(covered) / f64::from(replicates);
        assert!((0.91..=0.99).contains(&coverage), "coverage {coverage}");

        let points = noisy_line(&mut rng, 30, 1e-4, slope, 2e-6);
        let widths: Vec<f64> = [0.5, 0.8, 0.9, 0.95, 0.99]
            .into_iter()
            .map(|level| {
                let trend = theil_sen(&points, level).unwrap();
                assert!(trend.slope_low_m3_s_per_s <= trend.slope_m3_s_per_s);
                assert!(trend.slope_m3_s_per_s <= trend.slope_high_m3_s_per_s);
                assert!(
                    (trend.slope_low_m3_s_per_s..=trend.slope_high_m3_s_per_s).contains(&slope),
                    "level {level}: {trend:?}"
                );
                trend.slope_high_m3_s_per_s - trend.slope_low_m3_s_per_s
            })
            .collect();
        assert!(widths.windows(2).all(|w| w[0] < w[1]), "{widths:?}");
    }

    #[test]
    fn the_direction_follows_the_interval() {
        let mut rng = Lcg(7);
        let direction = |rng: &mut Lcg, slope: f64| {
            theil_sen(&noisy_line(rng, 20, 1e-4, slope, 2e-6), 0.95)
                .unwrap()
                .direction
        };
        assert_eq!(direction(&mut rng, 1e-11), Direction::Rising);
        assert_eq!(direction(&mut rng, -1e-11), Direction::Falling);
        assert_eq!(direction(&mut rng, 0.0), Direction::Steady);
        // A constant history: every slope 0, all flows tied, a zero-width interval at 0.
        let flat = obs(&[(0.0, 1e-4), (1.0, 1e-4), (2.0, 1e-4), (3.0, 1e-4)]);
        let trend = theil_sen(&flat, 0.95).unwrap();
        assert_eq!(trend.slope_low_m3_s_per_s, 0.0);
        assert_eq!(trend.slope_high_m3_s_per_s, 0.0);
        assert_eq!(trend.direction, Direction::Steady);
        assert_eq!(trend.time_to_reach(2e-4), None);
    }

    #[test]
    fn status_thresholds_are_inclusive_from_below() {
        let l = limits();
        assert_eq!(l.status(0.0), Status::Below);
        assert_eq!(l.status(1.4999e-4), Status::Below);
        assert_eq!(l.status(1.5e-4), Status::Warning);
        assert_eq!(l.status(1.9999e-4), Status::Warning);
        assert_eq!(l.status(2.0e-4), Status::Beyond);
        assert_eq!(l.status(1.0), Status::Beyond);
        assert_eq!(l.status(f64::NAN), Status::Beyond);
        for (status, label, name) in [
            (Status::Below, "below warning level", "below"),
            (Status::Warning, "warning", "warning"),
            (Status::Beyond, "beyond limit", "beyond"),
        ] {
            assert_eq!(status.label(), label);
            assert_eq!(status.as_str(), name);
            assert_eq!(
                serde_json::to_string(&status).unwrap(),
                format!("\"{name}\"")
            );
        }
    }

    #[test]
    fn a_rising_line_projects_its_crossings_in_the_future() {
        // 1e-4 m³/s at day 0, rising 1e-6 m³/s a day: warning (1.5e-4) at day 50, limit
        // (2e-4) at day 100.
        let per_day = 1e-6;
        let points: Vec<_> = (0..10)
            .map(|i| (f64::from(i) * DAY_S, 1e-4 + per_day * f64::from(i)))
            .collect();
        let h = health(&obs(&points), &limits(), 0.95).unwrap();
        assert_eq!(h.observations, 10);
        assert_eq!(h.latest.unwrap().t_s, 9.0 * DAY_S);
        assert_eq!(h.status, Some(Status::Below));
        assert_eq!(h.trend.unwrap().direction, Direction::Rising);
        let limit_t = h.projected_limit_t_s.unwrap();
        let warning_t = h.projected_warning_t_s.unwrap();
        assert!(
            (limit_t / DAY_S - 100.0).abs() < 1e-6,
            "{}",
            limit_t / DAY_S
        );
        assert!(
            (warning_t / DAY_S - 50.0).abs() < 1e-6,
            "{}",
            warning_t / DAY_S
        );

        // Once in the warning band, only the limit is projected.
        let points: Vec<_> = (0..10)
            .map(|i| (f64::from(i) * DAY_S, 1.6e-4 + per_day * f64::from(i)))
            .collect();
        let h = health(&obs(&points), &limits(), 0.95).unwrap();
        assert_eq!(h.status, Some(Status::Warning));
        assert!((h.projected_limit_t_s.unwrap() / DAY_S - 40.0).abs() < 1e-6);
        assert_eq!(h.projected_warning_t_s, None);
    }

    #[test]
    fn a_falling_or_flat_line_projects_nothing() {
        let points: Vec<_> = (0..10)
            .map(|i| (f64::from(i) * DAY_S, 1.4e-4 - 1e-6 * f64::from(i)))
            .collect();
        let h = health(&obs(&points), &limits(), 0.95).unwrap();
        assert_eq!(h.trend.unwrap().direction, Direction::Falling);
        assert_eq!(h.projected_limit_t_s, None);
        assert_eq!(h.projected_warning_t_s, None);
        assert_eq!(h.trend.unwrap().time_to_reach(2e-4), None);
    }

    #[test]
    fn a_pump_beyond_its_limit_has_no_limit_projection() {
        let points: Vec<_> = (0..5)
            .map(|i| (f64::from(i) * DAY_S, 1.8e-4 + 1e-5 * f64::from(i)))
            .collect();
        let h = health(&obs(&points), &limits(), 0.95).unwrap();
        assert_eq!(h.status, Some(Status::Beyond));
        assert!(h.trend.unwrap().slope_m3_s_per_s > 0.0);
        assert_eq!(h.projected_limit_t_s, None);
        assert_eq!(h.projected_warning_t_s, None);
    }

    #[test]
    fn a_line_past_the_limit_with_the_latest_below_is_due_now() {
        // The line (slope 1e-5 a day from 1e-4) passes the limit at day 10 and the warning at
        // day 5, but the latest estimate (day 12) is below the warning: both are due at day 12.
        // The latest is given first: it is found by its time.
        let mut points: Vec<_> = (0..10)
            .map(|i| (f64::from(i) * DAY_S, 1e-4 + 1e-5 * f64::from(i)))
            .collect();
        points.insert(0, (12.0 * DAY_S, 1.2e-4));
        let h = health(&obs(&points), &limits(), 0.95).unwrap();
        assert_eq!(h.latest.unwrap().t_s, 12.0 * DAY_S);
        assert_eq!(h.status, Some(Status::Below));
        let trend = h.trend.unwrap();
        assert!((trend.time_to_reach(2e-4).unwrap() / DAY_S - 10.0).abs() < 1e-6);
        assert_eq!(h.projected_limit_t_s, Some(12.0 * DAY_S));
        assert_eq!(h.projected_warning_t_s, Some(12.0 * DAY_S));
    }

    #[test]
    fn too_few_observations_give_a_status_but_no_trend() {
        let h = health(&[], &limits(), 0.95).unwrap();
        assert_eq!(
            h,
            PumpHealth {
                observations: 0,
                latest: None,
                status: None,
                trend: None,
                projected_limit_t_s: None,
                projected_warning_t_s: None,
            }
        );
        let two = obs(&[(0.0, 1e-4), (DAY_S, 1.6e-4)]);
        let h = health(&two, &limits(), 0.95).unwrap();
        assert_eq!(h.observations, 2);
        assert_eq!(h.latest, Some(two[1]));
        assert_eq!(h.status, Some(Status::Warning));
        assert_eq!(h.trend, None);
        assert_eq!(h.projected_limit_t_s, None);
        assert_eq!(
            theil_sen(&two, 0.95),
            Err(FleetError::TooFewPoints { got: 2, needed: 3 })
        );
        // Three at one time: the last given of them is the latest, and there is no trend.
        let same = obs(&[(5.0, 1e-4), (5.0, 1.1e-4), (5.0, 1.05e-4)]);
        let h = health(&same, &limits(), 0.95).unwrap();
        assert_eq!(h.latest, Some(same[2]));
        assert_eq!(h.trend, None);
        assert_eq!(
            theil_sen(&same, 0.95),
            Err(FleetError::TooFewPoints { got: 1, needed: 2 })
        );
    }

    #[test]
    fn errors_name_their_field_or_index() {
        limits().validate().unwrap();
        let cases = [
            (
                "reference_pressure_pa",
                HealthLimits {
                    reference_pressure_pa: f64::NAN,
                    ..limits()
                },
            ),
            (
                "reference_pressure_pa",
                HealthLimits {
                    reference_pressure_pa: 0.0,
                    ..limits()
                },
            ),
            (
                "warning_m3_s",
                HealthLimits {
                    warning_m3_s: 0.0,
                    ..limits()
                },
            ),
            (
                "warning_m3_s",
                HealthLimits {
                    warning_m3_s: f64::NEG_INFINITY,
                    ..limits()
                },
            ),
            (
                "limit_m3_s",
                HealthLimits {
                    limit_m3_s: f64::INFINITY,
                    ..limits()
                },
            ),
            (
                "limit_m3_s",
                HealthLimits {
                    limit_m3_s: -1.0,
                    ..limits()
                },
            ),
            (
                "warning_m3_s",
                HealthLimits {
                    warning_m3_s: 2.0e-4,
                    ..limits()
                },
            ),
        ];
        for (field, l) in cases {
            match l.validate() {
                Err(FleetError::BadLimits { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
            match health(&[], &l, 0.95) {
                Err(FleetError::BadLimits { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        let err = HealthLimits {
            warning_m3_s: 3e-4,
            ..limits()
        }
        .validate()
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "health limit `warning_m3_s` must be below the limit of 0.0002 m³/s (got 0.0003 m³/s)"
        );

        let mut points = obs(&[(0.0, 1e-4), (1.0, 1e-4), (2.0, 1e-4), (3.0, 1e-4)]);
        points[2].t_s = f64::NAN;
        points[3].case_drain_m3_s = f64::INFINITY;
        for result in [
            theil_sen(&points, 0.95).map(|_| ()),
            health(&points, &limits(), 0.95).map(|_| ()),
        ] {
            match result {
                Err(FleetError::BadObservation { index: 2, reason }) => {
                    assert_eq!(reason, "time t_s must be finite (got NaN s)")
                }
                other => panic!("{other:?}"),
            }
        }
        points[2].t_s = 2.0;
        let err = health(&points, &limits(), 0.95).unwrap_err();
        assert_eq!(
            err.to_string(),
            "observation 3: case_drain_m3_s must be finite (got inf m³/s)"
        );
        // A non-finite observation is an error even when too few for a trend.
        assert!(matches!(
            health(&points[3..], &limits(), 0.95),
            Err(FleetError::BadObservation { index: 0, .. })
        ));

        let good = obs(&[(0.0, 1e-4), (1.0, 1e-4), (2.0, 1e-4)]);
        for level in [0.0, 1.0, -0.5, 95.0, f64::NAN] {
            for result in [
                theil_sen(&good, level).map(|_| ()),
                health(&good, &limits(), level).map(|_| ()),
                health(&[], &limits(), level).map(|_| ()),
            ] {
                match result {
                    Err(FleetError::BadLevel { level: l }) => {
                        assert!(l == level || (l.is_nan() && level.is_nan()))
                    }
                    other => panic!("{level}: {other:?}"),
                }
            }
        }
        assert_eq!(
            FleetError::BadLevel { level: 95.0 }.to_string(),
            "the confidence level must lie strictly between 0 and 1 (got 95)"
        );
    }

    #[test]
    fn pump_health_round_trips_through_json() {
        let mut rng = Lcg(42);
        let mut points = noisy_line(&mut rng, 20, 1.6e-4, 1e-11, 2e-6);
        points.push(Observation {
            t_s: 1.7e9 + 20.0 * DAY_S,
            case_drain_m3_s: 1.7e-4,
        });
        let h = health(&points, &limits(), 0.9).unwrap();
        assert_eq!(h.status, Some(Status::Warning));
        assert!(h.trend.is_some() && h.projected_limit_t_s.is_some());
        let json = serde_json::to_string(&h).unwrap();
        assert!(json.contains(r#""status":"warning""#), "{json}");
        assert!(json.contains(r#""direction":"rising""#), "{json}");
        assert!(json.contains(r#""projected_warning_t_s":null"#), "{json}");
        let back: PumpHealth = serde_json::from_str(&json).unwrap();
        assert_eq!(back, h);

        let empty = health(&[], &limits(), 0.9).unwrap();
        let back: PumpHealth =
            serde_json::from_str(&serde_json::to_string(&empty).unwrap()).unwrap();
        assert_eq!(back, empty);
        let l: HealthLimits =
            serde_json::from_str(&serde_json::to_string(&limits()).unwrap()).unwrap();
        assert_eq!(l, limits());
    }
}
