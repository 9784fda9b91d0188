//! Step-response features (thesis eqs. 2.27–2.28): overshoot and 10–90 % rise time.

use serde::{Deserialize, Serialize};

/// Features of one signal's response to a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepFeatures {
    /// Value before the step (signal unit).
    pub initial: f64,
    /// Value the response settles to (signal unit).
    pub settled: f64,
    /// Extreme value in the step's direction (signal unit).
    pub peak: f64,
    /// Overshoot `(peak − settled)/(settled − initial)`, percent (eq. 2.27).
    pub overshoot_percent: f64,
    /// Time from 10 % to 90 % of the step `settled − initial`, s (eq. 2.28); `None` if the
    /// response never reaches 90 % within the record.
    pub rise_time_s: Option<f64>,
}

/// Features of `y(t)` for a step from `initial` to `settled` (pass the exact steady states when
/// known; the record's first and last samples otherwise). Samples before `t_step_s` are ignored.
///
/// Crossing times are interpolated linearly between samples.
pub fn step_features(
    t_s: &[f64],
    y: &[f64],
    t_step_s: f64,
    initial: f64,
    settled: f64,
) -> StepFeatures {
    let step = settled - initial;
    let dir = step.signum();
    let after = t_s.iter().zip(y).filter(|(t, _)| **t >= t_step_s);
    let peak = after
        .clone()
        .map(|(_, v)| *v)
        .fold(initial, |m, v| if (v - m) * dir > 0.0 { v } else { m });
    let crossing = |level: f64| -> Option<f64> {
        let mut prev: Option<(f64, f64)> = None;
        for (&t, &v) in after.clone() {
            if (v - level) * dir >= 0.0 {
                return Some(match prev {
                    Some((t0, v0)) if v != v0 => t0 + (level - v0) / (v - v0) * (t - t0),
                    _ => t,
                });
            }
            prev = Some((t, v));
        }
        None
    };
    let rise_time_s = match (
        crossing(initial + 0.1 * step),
        crossing(initial + 0.9 * step),
    ) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let overshoot_percent = if step == 0.0 {
        0.0
    } else {
        100.0 * (peak - settled) / step
    };
    StepFeatures {
        initial,
        settled,
        peak,
        overshoot_percent,
        rise_time_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_response_has_its_textbook_overshoot_and_rise_time() {
        // y = 1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t): overshoot exp(−πζ/√(1−ζ²)).
        let (zeta, wn) = (0.5f64, 100.0f64);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let t: Vec<f64> = (0..20001).map(|i| i as f64 * 1e-5).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                1.0 - (-zeta * wn * t).exp()
                    * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin())
            })
            .collect();
        let f = step_features(&t, &y, 0.0, 0.0, 1.0);
        let expected = 100.0 * (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            (f.overshoot_percent - expected).abs() < 1e-3,
            "{} vs {expected}",
            f.overshoot_percent
        );
        // 10–90 % rise time of this system ≈ 1.6533/ω_n (numerically, for ζ = 0.5).
        let rise = f.rise_time_s.unwrap();
        assert!((rise * wn - 1.6390).abs() < 0.01, "{}", rise * wn);
    }

    #[test]
    fn falling_steps_and_unfinished_records() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 0.5, -0.2, 0.0];
        let f = step_features(&t, &y, 0.0, 1.0, 0.0);
        assert!((f.overshoot_percent - 20.0).abs() < 1e-12);
        let f = step_features(&t, &[1.0, 0.95, 0.9, 0.85], 0.0, 1.0, 0.0);
        assert_eq!(f.rise_time_s, None);
    }
}
