//! The time base: from a time column (checked for gaps, made uniform) or from a sample rate
//! (the options, the preamble, the fallback).
//!
//! A time column's steps are compared with their median Δt:
//! - a step over 2 Δt is a gap (dropped samples): rejected, naming the line;
//! - steps within 1 % of Δt: uniform, rate = (n − 1) / (t_last − t_first);
//! - larger jitter, but every stamp within Δt/2 of the uniform grid through the first and last:
//!   uniform samples printed with too few digits; kept as they are, with a warning;
//! - otherwise the sampling really is irregular: resampled linearly onto t₀ + k·Δt, with a
//!   warning.

use super::body::{Body, line_of_row};
use super::columns::Plan;
use super::dialect::{Sniffed, preamble_rate};
use super::error::{LogError, num};
use super::{LogErrorKind, ReadOptions};

/// Jitter of the steps, relative to Δt, above which the stamps are looked at more closely.
const JITTER: f64 = 0.01;
/// A step longer than this many Δt is a gap.
const GAP: f64 = 2.0;

/// Uniform samples.
#[derive(Debug)]
pub(crate) struct Timed {
    pub rate_hz: f64,
    pub start_s: f64,
    pub len: usize,
    /// In the plan's channel order.
    pub values: Vec<Vec<f64>>,
}

/// Make the body uniform and find its rate.
pub(crate) fn time_base(
    source: &str,
    text: &[u8],
    sniffed: &Sniffed,
    plan: &Plan,
    body: Body,
    options: &ReadOptions,
    warnings: &mut Vec<String>,
) -> Result<Timed, LogError> {
    let err = |kind| LogError::new(source, kind);
    // Rows of the block read are counted after the non-blank lines before it.
    // The record of a sample, past the rows dropped for repeating a time.
    let record_of_row = {
        let (before, dropped) = (body.records_before, body.dropped.clone());
        move |row: usize| {
            let mut record = before + row;
            for &d in &dropped {
                if d <= record {
                    record += 1;
                }
            }
            record
        }
    };
    let from_preamble = sniffed
        .preamble
        .iter()
        .find_map(|(line, k, v)| preamble_rate(k, v).map(|r| (*line, r)));
    let option_rate = match options.sample_rate_hz {
        Some(r) if !(r.is_finite() && r > 0.0) => {
            return Err(err(LogErrorKind::BadSampleRate {
                found: format!("{r} Hz (in the options)"),
            }));
        }
        r => r,
    };

    let Some(time) = body.time else {
        let rate_hz = match (option_rate, &from_preamble) {
            (Some(r), _) => r,
            (None, Some((_, Ok(r)))) => *r,
            (None, Some((line, Err(found)))) => {
                return Err(err(LogErrorKind::BadSampleRate {
                    found: found.clone(),
                })
                .at_line(*line));
            }
            (None, None) => match options.fallback_sample_rate_hz {
                Some(r) if r.is_finite() && r > 0.0 => {
                    warnings.push(format!(
                        "no time column and no sample rate; rows read as {} Hz",
                        num(&r)
                    ));
                    r
                }
                _ => {
                    return Err(err(LogErrorKind::NoSampleRate {
                        headerless: sniffed.dialect.headerless,
                    }));
                }
            },
        };
        // A rate so small that the rows span no finite time (a subnormal `rate=1e-310 kHz`) is
        // no rate: the log's duration would be infinite.
        if !(body.rows as f64 / rate_hz).is_finite() {
            let found = format!("{rate_hz:.3e} Hz");
            let e = err(LogErrorKind::BadSampleRate { found });
            return Err(match (option_rate, &from_preamble) {
                (None, Some((line, _))) => e.at_line(*line),
                _ => e,
            });
        }
        return Ok(Timed {
            rate_hz,
            start_s: 0.0,
            len: body.rows,
            values: body.values,
        });
    };

    let (time_col, time_header) = plan
        .time
        .as_ref()
        .map_or((0, ""), |t| (t.column, t.header.as_str()));
    let n = time.len();
    if n < 2 {
        return Err(err(LogErrorKind::TooFewSamples {
            got: n,
            needed: options.min_samples.max(2),
        }));
    }
    let (first, last) = (time.first(), time.last());
    // The times written out only where they are needed: when the counts of the steps did not
    // give their median, for a gap's place, and for irregular sampling.
    let mut written: Option<Vec<f64>> = None;
    let steps = match time.steps() {
        Some(steps) => steps,
        None => Steps::of(written.insert(time.values())),
    };
    let dt = steps.median;

    // The first gap, if any step is one.
    let gap = GAP * dt * (1.0 + 1e-9);
    if steps.max > gap
        && let Some((i, step)) = written
            .get_or_insert_with(|| time.values())
            .windows(2)
            .map(|w| w[1] - w[0])
            .enumerate()
            .find(|&(_, step)| step > gap)
    {
        let e = err(LogErrorKind::TimeGap {
            gap_s: step,
            interval_s: dt,
        })
        .at_column(time_col, time_header);
        return Err(match line_of_row(text, sniffed, record_of_row(i + 1)) {
            Some(line) => e.at_line(line),
            None => e,
        });
    }
    // |step − dt| / dt falls with the step below dt and rises above it (rounding is
    // monotonic): the largest is at the shortest or the longest step.
    let jitter = [steps.min, steps.max]
        .into_iter()
        .fold(0.0_f64, |j, step| j.max((step - dt).abs() / dt));
    let mean_dt = (last - first) / (n - 1) as f64;
    let rate_hz = 1.0 / mean_dt;
    // A rate so small that the samples span no finite time (stamps near f64::MAX) is no rate.
    if !(rate_hz.is_finite() && rate_hz > 0.0 && dt > 0.0 && (n as f64 / rate_hz).is_finite()) {
        return Err(err(LogErrorKind::BadSampleRate {
            found: format!("{rate_hz:.3e} Hz from the time column"),
        })
        .at_column(time_col, time_header));
    }
    for (what, other) in [
        ("the options", option_rate),
        ("the preamble", from_preamble.and_then(|(_, r)| r.ok())),
    ] {
        if let Some(r) = other
            && (r - rate_hz).abs() > JITTER * rate_hz
        {
            warnings.push(format!(
                "the time column gives {} Hz, {what} {} Hz; the time column is used",
                num(&rate_hz),
                num(&r)
            ));
        }
    }

    if jitter <= JITTER {
        return Ok(Timed {
            rate_hz,
            start_s: first,
            len: n,
            values: body.values,
        });
    }
    let time = written.unwrap_or_else(|| time.values());
    let off_grid = time
        .iter()
        .enumerate()
        .map(|(i, &t)| (t - (first + i as f64 * mean_dt)).abs())
        .fold(0.0, f64::max);
    if off_grid <= 0.5 * mean_dt {
        warnings.push(format!(
            "time stamps jitter up to {:.1} % of the sample interval but stay within half an \
             interval of a uniform {} Hz grid (printed with few digits?); samples kept as they are",
            jitter * 100.0,
            num(&rate_hz)
        ));
        return Ok(Timed {
            rate_hz,
            start_s: first,
            len: n,
            values: body.values,
        });
    }

    // Irregular sampling: onto the uniform grid of the median step. No gaps, so at most 2n.
    let count = ((last - first) / dt).floor();
    if !(count.is_finite() && count >= 0.0 && count <= 2.0 * n as f64) {
        return Err(err(LogErrorKind::BadSampleRate {
            found: format!("{} Hz from the time column", num(&(1.0 / dt))),
        }));
    }
    let len = count as usize + 1;
    let values = body
        .values
        .iter()
        .map(|y| resample(&time, y, first, dt, len))
        .collect();
    warnings.push(format!(
        "time column jitter up to {:.1} % of the sample interval; resampled linearly onto a \
         uniform {} Hz grid ({n} rows → {len} samples)",
        jitter * 100.0,
        num(&(1.0 / dt))
    ));
    Ok(Timed {
        rate_hz: 1.0 / dt,
        start_s: first,
        len,
        values,
    })
}

/// The steps of a time column: the median (the step at `len / 2` of the steps in total order,
/// as `select_nth_unstable_by(len / 2, f64::total_cmp)` finds it), the shortest and the
/// longest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Steps {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// The steps sampled to find a window around their median, and the rank of the window's ends
/// in the sorted sample on either side of its middle.
const SAMPLE: usize = 1024;
const WINDOW: usize = 64;

/// A key that orders f64 as `f64::total_cmp` does.
fn total_key(x: f64) -> i64 {
    let b = x.to_bits() as i64;
    b ^ (((b >> 63) as u64) >> 1) as i64
}

/// The f64 of a [`total_key`] (the map is its own inverse).
fn from_total_key(k: i64) -> f64 {
    f64::from_bits((k ^ (((k >> 63) as u64) >> 1) as i64) as u64)
}

impl Steps {
    /// The steps of `time` (at least two values). Without a copy of the steps: a sample of
    /// them brackets the median between two of its values, one pass counts the steps below,
    /// at and above those and keeps the few between them, in which the median is then found.
    /// Where the bracket misses, the steps are copied and the median selected.
    pub(crate) fn of(time: &[f64]) -> Steps {
        if time.len() > 8 * SAMPLE
            && let Some(steps) = Self::bracketed(time)
        {
            return steps;
        }
        Self::selected(time)
    }

    /// Copy and select.
    fn selected(time: &[f64]) -> Steps {
        let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        let (mut min, mut max) = (f64::NAN, f64::NAN);
        if let Some(&s) = steps.first() {
            let (lo, hi) = steps
                .iter()
                .fold((total_key(s), total_key(s)), |(lo, hi), &s| {
                    (lo.min(total_key(s)), hi.max(total_key(s)))
                });
            (min, max) = (from_total_key(lo), from_total_key(hi));
        }
        let mid = steps.len() / 2;
        let median = match steps.get_mut(..) {
            Some(all) if !all.is_empty() => *all.select_nth_unstable_by(mid, f64::total_cmp).1,
            _ => f64::NAN,
        };
        Steps { median, min, max }
    }

    /// The sample's bracket, or `None` where the median is not inside it (or too many steps
    /// are, or a step is not above 0: the times of a block increase, so none is). Positive
    /// f64 (up to +inf) order as their bits do, which are then the keys.
    fn bracketed(time: &[f64]) -> Option<Steps> {
        let n = time.len().checked_sub(1)?;
        let step = |i: usize| match (time.get(i), time.get(i + 1)) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        let mut sample: Vec<u64> = (0..SAMPLE)
            .map(|k| step(k * n / SAMPLE).to_bits())
            .collect();
        sample.sort_unstable();
        let lo = *sample.get(SAMPLE / 2 - WINDOW)?;
        let hi = *sample.get(SAMPLE / 2 + WINDOW)?;
        // Steps strictly between the ends: at most a quarter of them.
        let cap = n / 4;
        let mut inside: Vec<u64> = Vec::new();
        let (mut below, mut at_lo, mut above) = (0usize, 0usize, 0usize);
        let (mut min, mut max) = (u64::MAX, 0u64);
        for (a, b) in time.iter().zip(time.iter().skip(1)) {
            let k = (b - a).to_bits();
            min = min.min(k);
            max = max.max(k);
            below += usize::from(k < lo);
            at_lo += usize::from(k == lo);
            above += usize::from(k > hi);
            if lo < k && k < hi {
                if inside.len() == cap {
                    return None;
                }
                inside.push(k);
            }
        }
        // Every step above 0 and no NaN (sign bit clear, at most +inf).
        if min == 0 || max > f64::INFINITY.to_bits() {
            return None;
        }
        let kept = inside.len();
        // The rest are at `hi` (none when the ends are one value).
        let at_hi = n - below - at_lo - kept - above;
        let mid = n / 2;
        let median = if mid < below {
            return None;
        } else if mid < below + at_lo {
            lo
        } else if mid < below + at_lo + kept {
            *inside.select_nth_unstable(mid - below - at_lo).1
        } else if mid < below + at_lo + kept + at_hi {
            hi
        } else {
            return None;
        };
        Some(Steps {
            median: f64::from_bits(median),
            min: f64::from_bits(min),
            max: f64::from_bits(max),
        })
    }
}

/// `y(t)` at `t0 + k·dt`, k < `len`, by linear interpolation (held at the ends).
fn resample(t: &[f64], y: &[f64], t0: f64, dt: f64, len: usize) -> Vec<f64> {
    let n = t.len().min(y.len());
    let mut out = Vec::with_capacity(len);
    let mut j = 0usize;
    for k in 0..len {
        let tk = t0 + k as f64 * dt;
        while j + 2 < n && t[j + 1] <= tk {
            j += 1;
        }
        let v = match (t.get(j), t.get(j + 1), y.get(j), y.get(j + 1)) {
            (Some(&ta), Some(&tb), Some(&ya), Some(&yb)) => {
                let w = ((tk - ta) / (tb - ta)).clamp(0.0, 1.0);
                // A convex combination, clamped: finite whenever ya and yb are.
                (ya * (1.0 - w) + yb * w).clamp(ya.min(yb), ya.max(yb))
            }
            (_, _, Some(&ya), _) => ya,
            _ => 0.0,
        };
        out.push(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_steps_are_those_of_a_copy_selected() {
        let mut rng_state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            rng_state ^= rng_state << 13;
            rng_state ^= rng_state >> 7;
            rng_state ^= rng_state << 17;
            rng_state
        };
        for case in 0..12 {
            let n = [20_000, 50_001, 9_000][case % 3];
            let mut t = Vec::with_capacity(n);
            let mut x = -3.0;
            for i in 0..n {
                x += match case / 3 {
                    // Printed 0.1 ms steps, read back: a few distinct steps.
                    0 => {
                        let v: f64 = format!("{:.4}", i as f64 * 1e-4).parse().unwrap();
                        v - x
                    }
                    // Jitter over a continuum.
                    1 => 1e-3 * (1.0 + (next() % 1000) as f64 * 1e-5),
                    // Two steps, half and half, and a gap.
                    2 => {
                        if i == n / 3 {
                            1.0
                        } else if next() % 2 == 0 {
                            1e-3
                        } else {
                            2e-3
                        }
                    }
                    // Steps that grow: the sample's bracket is narrow.
                    _ => 1e-6 * (1.0 + i as f64),
                };
                t.push(x);
            }
            t.dedup();
            assert!(
                Steps::bracketed(&t).is_some(),
                "case {case}: the bracket missed"
            );
            let got = Steps::of(&t);
            let want = Steps::selected(&t);
            assert_eq!(
                (got.median.to_bits(), got.min.to_bits(), got.max.to_bits()),
                (
                    want.median.to_bits(),
                    want.min.to_bits(),
                    want.max.to_bits()
                ),
                "case {case}"
            );
            let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let min = steps.iter().copied().fold(f64::INFINITY, f64::min);
            let max = steps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert_eq!((got.min, got.max), (min, max), "case {case}");
        }
    }

    #[test]
    fn resamples_a_line_exactly() {
        let t = [0.0, 0.9, 2.1, 3.0, 4.05];
        let y: Vec<f64> = t.iter().map(|t| 2.0 * t + 1.0).collect();
        let r = resample(&t, &y, 0.0, 1.0, 5);
        for (k, v) in r.iter().enumerate() {
            assert!((v - (2.0 * k as f64 + 1.0)).abs() < 1e-12, "{k}: {v}");
        }
    }
}
