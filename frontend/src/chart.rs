//! Chart maths: display units, axis ranges and the numbers printed beside each chart.
//!
//! Plain functions over slices, independent of the plotting library.

/// A quantity as shown on screen: its SI series converted to the display unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Time, shown in milliseconds.
    Time,
    /// A pressure, shown in megapascals.
    Pressure,
    /// An angle, shown in degrees.
    Angle,
}

impl Quantity {
    /// The display unit's symbol.
    pub fn unit(self) -> &'static str {
        match self {
            Self::Time => "ms",
            Self::Pressure => "MPa",
            Self::Angle => "°",
        }
    }

    /// Convert one SI value (s, Pa, rad) to the display unit.
    pub fn display(self, si: f64) -> f64 {
        match self {
            Self::Time => si * 1e3,
            Self::Pressure => si * 1e-6,
            Self::Angle => si.to_degrees(),
        }
    }

    /// Convert a series of SI values to the display unit.
    pub fn display_all(self, si: &[f64]) -> Vec<f64> {
        si.iter().map(|&v| self.display(v)).collect()
    }

    /// Decimals that suit a value of this quantity in its display unit.
    pub fn decimals(self) -> usize {
        match self {
            Self::Time => 1,
            Self::Pressure => 2,
            Self::Angle => 2,
        }
    }

    /// `"12.34 MPa"`: a display-unit value with its unit.
    pub fn format(self, display_value: f64) -> String {
        let unit = self.unit();
        let separator = if unit == "°" { "" } else { " " };
        format!("{display_value:.*}{separator}{unit}", self.decimals())
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_from_si() {
        assert_eq!(Quantity::Time.display(0.05), 50.0);
        assert_eq!(Quantity::Pressure.display(16.5e6), 16.5);
        assert!((Quantity::Angle.display(std::f64::consts::PI / 2.0) - 90.0).abs() < 1e-12);
        assert_eq!(Quantity::Pressure.display_all(&[1e6, 2e6]), vec![1.0, 2.0]);
    }

    #[test]
    fn values_print_with_their_unit() {
        assert_eq!(Quantity::Pressure.format(16.456), "16.46 MPa");
        assert_eq!(Quantity::Time.format(50.0), "50.0 ms");
        assert_eq!(Quantity::Angle.format(12.345), "12.35°");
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
}
