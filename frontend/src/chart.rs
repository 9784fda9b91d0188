//! Chart maths: axis ranges, ticks, dates on a time axis, the point under the pointer and the
//! numbers printed beside each chart (display units are [`crate::units`]).
//!
//! Plain functions over slices, independent of the plotting library.

/// The closed range `[lo, hi]` of the finite values, or `None` when there are none.
pub fn extent(values: &[f64]) -> Option<(f64, f64)> {
    values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// An axis range for `values` with `pad` (a fraction of the span) added on both sides, so the line
/// does not run along the frame. A flat series gets a range of ±`pad`·|value| (or ±1 around 0);
/// no finite values give `(0, 1)`. Always `lo < hi`.
pub fn padded_range(values: &[f64], pad: f64) -> (f64, f64) {
    match extent(values) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi > lo => {
            let margin = (hi - lo) * pad;
            (lo - margin, hi + margin)
        }
        Some((v, _)) => {
            let margin = if v == 0.0 {
                1.0
            } else {
                v.abs() * pad.max(1e-3)
            };
            (v - margin, v + margin)
        }
    }
}

/// The exact range of a time axis: first to last sample, no padding (`(0, 1)` if degenerate).
pub fn time_range(t: &[f64]) -> (f64, f64) {
    match (t.first(), t.last()) {
        (Some(&a), Some(&b)) if a.is_finite() && b.is_finite() && b > a => (a, b),
        _ => (0.0, 1.0),
    }
}

/// The tick step of an axis over `[lo, hi]` with at most `ticks` labels: the smallest 1, 2 or 5
/// times a power of ten that fits (as plotters chooses its key points). `None` for an empty span.
pub fn tick_step(lo: f64, hi: f64, ticks: usize) -> Option<f64> {
    let span = (hi - lo).abs();
    if !span.is_finite() || span <= 0.0 {
        return None;
    }
    let rough = span / ticks.max(1) as f64;
    let power = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&step| step >= rough * (1.0 - 1e-9))
}

/// Decimals for the tick labels of such an axis: enough that neighbouring labels differ
/// (a step of 50 → 0, of 0.5 → 1, of 0.02 → 2), at most 6.
pub fn tick_decimals(lo: f64, hi: f64, ticks: usize) -> usize {
    match tick_step(lo, hi, ticks) {
        Some(step) => (-step.log10().floor()).clamp(0.0, 6.0) as usize,
        None => 0,
    }
}

/// What the numbers beside a chart say: the value at the start and end of the window and the peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub start: f64,
    pub end: f64,
    pub peak: f64,
}

/// Start, end and maximum of a series; `None` when it is empty or holds no finite value.
pub fn summary(values: &[f64]) -> Option<Summary> {
    let (_, peak) = extent(values)?;
    Some(Summary {
        start: *values.first()?,
        end: *values.last()?,
        peak,
    })
}

/// Pair two series into points, dropping pairs where either value is not finite.
pub fn points(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    x.iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect()
}

/// Unix seconds of an RFC 3339 time (`2026-03-01T10:00:00Z`) or a date (`2026-03-01`, midnight UTC).
pub fn unix_s(text: &str) -> Option<f64> {
    if let Ok(t) = chrono::DateTime::parse_from_rfc3339(text) {
        return Some(t.timestamp() as f64 + f64::from(t.timestamp_subsec_millis()) / 1e3);
    }
    // `FromStr` reads exactly `%Y-%m-%d` without chrono's format-string parser (smaller wasm).
    let date: chrono::NaiveDate = text.parse().ok()?;
    Some(date.and_hms_opt(0, 0, 0)?.and_utc().timestamp() as f64)
}

/// `2026-03-01` for Unix seconds (UTC), or `""` outside the calendar.
pub fn date(unix_s: f64) -> String {
    if !unix_s.is_finite() {
        return String::new();
    }
    chrono::DateTime::from_timestamp(unix_s.floor() as i64, 0)
        .map(|t| t.date_naive().to_string())
        .unwrap_or_default()
}

/// The date of an RFC 3339 time as written by the API, or the text itself if it does not parse.
pub fn date_of(text: &str) -> String {
    unix_s(text).map_or_else(|| text.to_owned(), date)
}

/// Index of the point whose x is nearest `x` (points sorted by x), or `None` for no points.
pub fn nearest(xs: &[f64], x: f64) -> Option<usize> {
    if xs.is_empty() || !x.is_finite() {
        return None;
    }
    let i = xs.partition_point(|&v| v < x);
    match (i.checked_sub(1), xs.get(i)) {
        (Some(lo), Some(&hi)) => Some(if (x - xs[lo]).abs() <= (hi - x).abs() {
            lo
        } else {
            i
        }),
        (Some(lo), None) => Some(lo),
        (None, _) => Some(0),
    }
}

/// A range for a log-scaled axis: the positive values' extent widened to whole decades
/// (`(1e-3, 1e1)`); `(1e-3, 1)` when there is no positive value.
pub fn decade_range(values: &[f64]) -> (f64, f64) {
    let positive: Vec<f64> = values.iter().copied().filter(|v| *v > 0.0).collect();
    match extent(&positive) {
        None => (1e-3, 1.0),
        Some((lo, hi)) => {
            let lo = 10f64.powf(lo.log10().floor());
            let hi = 10f64.powf(hi.log10().ceil());
            if hi > lo { (lo, hi) } else { (lo, lo * 10.0) }
        }
    }
}

/// The `data-chart` name of a per-channel chart: `prefix` for Ps (the chart pages and tests look
/// for first), `prefix-pcp`, `prefix-phi`, … for the others.
pub fn channel_chart_id(prefix: &str, channel: pumpwatch_core::log::Channel) -> String {
    if channel == pumpwatch_core::log::Channel::Ps {
        prefix.to_owned()
    } else {
        format!("{prefix}-{}", channel.name())
    }
}

/// A signal's min/max buckets as a band in display units: `(t s, low, high)` per bucket.
pub fn bucket_band(
    b: &pumpwatch_core::signal::MinMaxBuckets,
    q: crate::units::Quantity,
    u: crate::units::Units,
) -> Vec<(f64, f64, f64)> {
    b.t_s
        .iter()
        .zip(b.min.iter().zip(&b.max))
        .map(|(&t, (&lo, &hi))| (t, q.display(u, lo), q.display(u, hi)))
        .collect()
}

/// The line through the buckets' middles in display units: `(t s, (low + high) / 2)`. The band
/// alone reads faintly at a glance; the middles carry the shape, the band the extremes a bucket
/// hides.
pub fn bucket_middles(
    b: &pumpwatch_core::signal::MinMaxBuckets,
    q: crate::units::Quantity,
    u: crate::units::Units,
) -> Vec<(f64, f64)> {
    b.t_s
        .iter()
        .zip(b.min.iter().zip(&b.max))
        .map(|(&t, (&lo, &hi))| (t, q.display(u, 0.5 * (lo + hi))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_become_a_band_and_its_middles_in_display_units() {
        let b = pumpwatch_core::signal::MinMaxBuckets {
            t_s: vec![0.0, 0.5],
            min: vec![1e6, 2e6],
            max: vec![3e6, 2e6],
        };
        let bar = crate::units::Units {
            pressure: crate::units::PressureUnit::Bar,
            ..Default::default()
        };
        let q = crate::units::Quantity::Pressure;
        assert_eq!(
            bucket_band(&b, q, bar),
            vec![(0.0, 10.0, 30.0), (0.5, 20.0, 20.0)]
        );
        assert_eq!(bucket_middles(&b, q, bar), vec![(0.0, 20.0), (0.5, 20.0)]);
    }

    #[test]
    fn per_channel_chart_names() {
        use pumpwatch_core::log::Channel;
        assert_eq!(channel_chart_id("signals", Channel::Ps), "signals");
        assert_eq!(channel_chart_id("preview", Channel::Phi), "preview-phi");
    }

    #[test]
    fn extent_skips_non_finite_values() {
        assert_eq!(extent(&[]), None);
        assert_eq!(extent(&[f64::NAN]), None);
        assert_eq!(
            extent(&[3.0, f64::NAN, -1.0, f64::INFINITY, 2.0]),
            Some((-1.0, 3.0))
        );
    }

    #[test]
    fn padded_range_adds_a_margin_of_the_span() {
        assert_eq!(padded_range(&[0.0, 10.0], 0.05), (-0.5, 10.5));
        assert_eq!(padded_range(&[4.0, 2.0, 3.0], 0.0), (2.0, 4.0));
    }

    #[test]
    fn padded_range_is_never_empty() {
        assert_eq!(padded_range(&[], 0.05), (0.0, 1.0));
        assert_eq!(padded_range(&[0.0, 0.0], 0.05), (-1.0, 1.0));
        let (lo, hi) = padded_range(&[16.0; 5], 0.05);
        assert!(
            (lo - 15.2).abs() < 1e-12 && (hi - 16.8).abs() < 1e-12,
            "{lo} {hi}"
        );
        let (lo, hi) = padded_range(&[-2.0], 0.0);
        assert!(lo < -2.0 && hi > -2.0);
    }

    #[test]
    fn time_range_spans_the_samples() {
        assert_eq!(time_range(&[0.0, 200.0, 400.0]), (0.0, 400.0));
        assert_eq!(time_range(&[5.0]), (0.0, 1.0));
        assert_eq!(time_range(&[]), (0.0, 1.0));
    }

    #[test]
    fn tick_steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(tick_step(0.0, 400.0, 8), Some(50.0));
        assert_eq!(tick_step(3.0, 17.0, 10), Some(2.0));
        assert_eq!(tick_step(10.0, 18.0, 20), Some(0.5));
        assert_eq!(tick_step(0.0, 10.0, 10), Some(1.0));
        assert_eq!(tick_step(18.0, 10.0, 8), Some(1.0));
        assert_eq!(tick_step(1.0, 1.0, 8), None);
    }

    #[test]
    fn tick_decimals_follow_the_tick_step() {
        assert_eq!(tick_decimals(0.0, 400.0, 8), 0);
        assert_eq!(tick_decimals(3.0, 17.0, 10), 0);
        assert_eq!(tick_decimals(10.0, 18.0, 20), 1);
        assert_eq!(tick_decimals(0.0, 0.2, 10), 2);
        assert_eq!(tick_decimals(5.0, 5.0, 10), 0);
        assert_eq!(tick_decimals(0.0, 1e-12, 10), 6);
        assert_eq!(tick_decimals(0.0, f64::NAN, 10), 0);
    }

    #[test]
    fn summary_reports_start_end_and_peak() {
        let ps = [4.5, 4.5, 19.0, 17.2, 16.9];
        assert_eq!(
            summary(&ps),
            Some(Summary {
                start: 4.5,
                end: 16.9,
                peak: 19.0
            })
        );
        assert_eq!(summary(&[]), None);
    }

    #[test]
    fn points_pair_series_and_drop_gaps() {
        assert_eq!(
            points(&[0.0, 1.0, 2.0, 3.0], &[5.0, f64::NAN, 7.0]),
            vec![(0.0, 5.0), (2.0, 7.0)]
        );
    }

    #[test]
    fn times_read_as_unix_seconds_and_print_as_dates() {
        assert_eq!(unix_s("1970-01-02T00:00:00Z"), Some(86_400.0));
        assert_eq!(unix_s("1970-01-01T01:00:00+01:00"), Some(0.0));
        assert_eq!(unix_s("2026-03-01"), unix_s("2026-03-01T00:00:00Z"));
        assert_eq!(unix_s("yesterday"), None);
        assert_eq!(date(unix_s("2026-12-15T09:30:00Z").unwrap()), "2026-12-15");
        assert_eq!(date_of("2026-12-15T23:59:59.5Z"), "2026-12-15");
        assert_eq!(date_of("soon"), "soon");
        assert_eq!(date(f64::NAN), "");
    }

    #[test]
    fn nearest_finds_the_closest_point() {
        let xs = [0.0, 1.0, 2.0, 4.0];
        assert_eq!(nearest(&xs, -3.0), Some(0));
        assert_eq!(nearest(&xs, 1.4), Some(1));
        assert_eq!(nearest(&xs, 1.6), Some(2));
        assert_eq!(nearest(&xs, 3.1), Some(3));
        assert_eq!(nearest(&xs, 9.0), Some(3));
        assert_eq!(nearest(&[], 1.0), None);
        assert_eq!(nearest(&xs, f64::NAN), None);
    }

    #[test]
    fn decade_ranges_cover_the_positive_values() {
        assert_eq!(decade_range(&[0.002, 0.5, 0.0, -1.0]), (1e-3, 1.0));
        assert_eq!(decade_range(&[10.0]), (10.0, 100.0));
        assert_eq!(decade_range(&[]), (1e-3, 1.0));
    }
}
