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
    let (first, last) = (time[0], time[n - 1]);
    let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = steps.len() / 2;
    let (_, median, _) = steps.select_nth_unstable_by(mid, f64::total_cmp);
    let dt = *median;
    drop(steps);

    let mut jitter: f64 = 0.0;
    for (i, w) in time.windows(2).enumerate() {
        let step = w[1] - w[0];
        if step > GAP * dt * (1.0 + 1e-9) {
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
        jitter = jitter.max((step - dt).abs() / dt);
    }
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
    fn resamples_a_line_exactly() {
        let t = [0.0, 0.9, 2.1, 3.0, 4.05];
        let y: Vec<f64> = t.iter().map(|t| 2.0 * t + 1.0).collect();
        let r = resample(&t, &y, 0.0, 1.0, 5);
        for (k, v) in r.iter().enumerate() {
            assert!((v - (2.0 * k as f64 + 1.0)).abs() < 1e-12, "{k}: {v}");
        }
    }
}
