//! The onset rule on simulated transients, and step detection on synthetic logs.

use pumpwatch_core::grid::Grid;
use pumpwatch_core::params::{Factors, PumpParams};
use pumpwatch_core::scenario::{StepTest, simulate, simulate_onset_aligned};
use pumpwatch_core::steps::Sampled;
use pumpwatch_core::steps::{
    DEFAULT_ONSET_FRACTION, Levels, StepDetectionConfig, StepDirection, StepRejection,
    detect_steps, onset_time_s,
};

#[test]
fn aligned_window_equals_a_step_time_window_shifted_by_the_onset_delay() {
    let params = PumpParams::default();
    let test = StepTest::default();
    let (aligned, delay) = simulate_onset_aligned(&params, &test, DEFAULT_ONSET_FRACTION).unwrap();
    assert!(delay > 0.0 && delay < 0.01, "onset delay {delay} s");
    // The same response with the orifice switching `delay` earlier, on the same grid.
    let shifted = simulate(
        &params,
        &StepTest {
            t_step_s: test.t_step_s - delay,
            ..test
        },
    )
    .unwrap();
    let d = aligned.deviation_from(&shifted);
    assert!(
        d.ps_of_step < 2e-4 && d.pcp_of_step < 2e-4 && d.phi_rad < 2e-4,
        "{d:?}"
    );
    // And the onset of the aligned window is at the grid's step time.
    let grid = test.grid_s();
    let dt = grid[1] - grid[0];
    let levels = Levels {
        before_pa: aligned.before.state[6],
        after_pa: aligned.after.state[6],
    };
    let t_on = onset_time_s(&aligned.ps_pa, 0.0, dt, levels, DEFAULT_ONSET_FRACTION).unwrap();
    // Linear interpolation on the 1.34 ms grid places it within a fraction of a sample.
    assert!((t_on - test.t_step_s).abs() < 0.3 * dt, "onset at {t_on} s");
}

#[test]
fn onset_delay_over_the_factor_box_stays_inside_the_probe() {
    let mut delays = Vec::new();
    for f in Factors::table_4_2_corners() {
        let p = PumpParams::default().with_factors(&f);
        let (_, delay) =
            simulate_onset_aligned(&p, &StepTest::default(), DEFAULT_ONSET_FRACTION).unwrap();
        delays.push(delay);
    }
    let (lo, hi) = delays
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &d| (a.min(d), b.max(d)));
    println!(
        "onset delay over the 16 corners: {:.3} … {:.3} ms",
        lo * 1e3,
        hi * 1e3
    );
    assert!(lo > 0.0 && hi < 0.015, "{lo} … {hi}");
}

/// A synthetic log: first-order steps of the pump pressure at the given times.
fn synthetic(steps: &[(f64, bool)], rate_hz: f64, duration_s: f64) -> Vec<f64> {
    let n = (duration_s * rate_hz) as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / rate_hz;
            let mut level = 3.5e6;
            for &(ts, up) in steps {
                if t >= ts {
                    let target = if up { 15.5e6 } else { 3.5e6 };
                    let from = level;
                    level = target + (from - target) * (-(t - ts) / 0.01).exp();
                }
            }
            level + 0.02e6 * (2.0 * std::f64::consts::PI * 270.0 * t).sin()
        })
        .collect()
}

#[test]
fn steps_are_found_and_judged() {
    let rate = 5_000.0;
    let times = [
        (0.03, true), // window would start before the log
        (1.0, false),
        (2.0, true),  // usable
        (3.0, false), // falling, and the next step comes inside its window
        (3.2, true),  // too soon after the previous
        (4.0, false),
        (5.0, true),  // usable
        (5.2, false), // interrupts the previous window
        (6.0, true),  // cut off by the end
    ];
    let x = synthetic(&times, rate, 6.2);
    let grid = Grid::default();
    let found = detect_steps(
        Sampled {
            values: &x,
            start_s: 0.0,
            rate_hz: rate,
        },
        None,
        0.3,
        &grid,
        &StepDetectionConfig::default(),
    );
    assert_eq!(found.len(), times.len(), "{found:#?}");
    for (step, &(t, up)) in found.iter().zip(&times) {
        assert_eq!(
            step.direction,
            if up {
                StepDirection::Rising
            } else {
                StepDirection::Falling
            }
        );
        // 10 % of a 10 ms first-order rise is at 1.05 ms.
        let expected = t + 0.01 * (1.0f64 / 0.9).ln();
        assert!(
            (step.onset_s - expected).abs() < 0.2e-3,
            "step at {t}: onset {} vs {expected}",
            step.onset_s
        );
    }
    let reasons: Vec<Option<&'static str>> = found
        .iter()
        .map(|s| {
            s.rejection.map(|r| match r {
                StepRejection::CutOffAtStart { .. } => "start",
                StepRejection::Falling => "falling",
                StepRejection::TooSoonAfterPrevious { .. } => "soon",
                StepRejection::InterruptedByNext { .. } => "interrupted",
                StepRejection::CutOffAtEnd { .. } => "end",
                _ => "other",
            })
        })
        .collect();
    assert_eq!(
        reasons,
        [
            Some("start"),
            Some("falling"),
            None,
            Some("interrupted"),
            Some("soon"),
            Some("falling"),
            Some("interrupted"),
            Some("soon"),
            Some("end")
        ]
    );
    let usable = &found[2];
    assert!(
        (usable.levels.before_pa - 3.5e6).abs() < 0.03e6,
        "{usable:?}"
    );
    assert!(
        (usable.levels.after_pa - 15.5e6).abs() < 0.03e6,
        "{usable:?}"
    );
}

/// The step at 1 s seen with the swash angle at its stop (0.3 rad) from 1.01 s for `contact_s`.
fn detect_with_stop_contact(contact_s: f64) -> pumpwatch_core::steps::DetectedStep {
    let rate = 2_000.0;
    let x = synthetic(&[(1.0, true)], rate, 2.0);
    let phi: Vec<f64> = (0..x.len())
        .map(|i| {
            let t = i as f64 / rate;
            if t > 1.01 && t < 1.01 + contact_s {
                0.30
            } else {
                0.15
            }
        })
        .collect();
    let sampled = |values| Sampled {
        values,
        start_s: 0.0,
        rate_hz: rate,
    };
    let found = detect_steps(
        sampled(&x),
        Some(sampled(&phi)),
        0.3,
        &Grid::default(),
        &StepDetectionConfig::default(),
    );
    assert_eq!(found.len(), 1);
    found[0]
}

#[test]
fn a_saturated_step_is_rejected() {
    // 60 ms at the stop, beyond the 50 ms accepted.
    let step = detect_with_stop_contact(0.06);
    let r = step.rejection.expect("rejected");
    assert!(matches!(r, StepRejection::Saturated { .. }), "{r:?}");
    assert!(r.to_string().contains("saturated"), "{r}");
    assert!((step.stop_contact_s - 0.06).abs() < 1.5e-3, "{step:?}");

    // A 30 ms touch at the overshoot peak is kept, and reported.
    let step = detect_with_stop_contact(0.03);
    assert!(step.is_usable(), "{step:?}");
    assert!((step.stop_contact_s - 0.03).abs() < 1.5e-3, "{step:?}");
}

#[test]
fn an_unmeasured_level_survives_json_and_is_not_shown_as_a_number() {
    let levels = Levels {
        before_pa: f64::NAN,
        after_pa: 15e6,
    };
    assert_eq!(levels.measured(), None);
    // serde_json writes NaN as null; it must read back (the browser reads these bodies).
    let json = serde_json::to_string(&levels).unwrap();
    assert_eq!(json, r#"{"before_pa":null,"after_pa":15000000.0}"#);
    let back: Levels = serde_json::from_str(&json).unwrap();
    assert!(back.before_pa.is_nan() && back.after_pa == 15e6);
    let both = Levels {
        before_pa: 3e6,
        after_pa: 15e6,
    };
    assert_eq!(both.measured(), Some((3e6, 15e6)));
}
