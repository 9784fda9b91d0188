//! The steady-state leakage fit (Appendix C.1): synthetic logs from Table C.1's parameters, in
//! psi and L/min with noise, read by the log reader and fitted back; each error path.

use pumpwatch_core::leakage::{
    LeakageError, LeakageFit, LeakageFitOptions, LeakageInput, fit_leakage,
};
use pumpwatch_core::log::{Channel, Log, PSI_PA, ReadOptions, read_log};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Table C.1: (serial, R_slope m³/(s·Pa), y_int m³/s).
const PUMPS: [(&str, f64, f64); 3] = [
    ("165", 1.06e-11, 1.47e-5),
    ("167", 8.75e-12, -4.58e-6),
    ("172", 1.33e-12, 3.78e-6),
];

const LPM_PER_M3_S: f64 = 60_000.0;

/// The thesis's test as a DAQ would log it: 10 levels from 1000 to 2800 psi, 10 s each at
/// `rate` Hz, 0.5 s ramps between them, a standby start at 300 psi, Ps noise σ 5 psi with a
/// 10 psi ripple, flow noise σ 2 %, the temperature creeping up 7 °C.
fn plateau_log(r_slope: f64, y_int: f64, rate: f64, seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).unwrap();
    let mut targets = vec![300.0];
    targets.extend((0..10).map(|k| 1000.0 + 200.0 * f64::from(k)));
    let mut out =
        String::from("Serial: test\nTime [s],Ps [psi],Case drain flow [L/min],Temperature [°C]\n");
    let (hold, ramp) = ((10.0 * rate) as usize, (0.5 * rate) as usize);
    let mut i = 0usize;
    for (k, &target) in targets.iter().enumerate() {
        let previous = if k == 0 { target } else { targets[k - 1] };
        for j in 0..ramp + hold {
            let t = i as f64 / rate;
            let level = if j < ramp {
                previous + (target - previous) * j as f64 / ramp as f64
            } else {
                target
            };
            let ps_psi = level
                + 5.0 * unit.sample(&mut rng)
                + 10.0 * (2.0 * std::f64::consts::PI * 29.0 * t).sin();
            let q = r_slope * level * PSI_PA + y_int;
            let q_lpm = q * LPM_PER_M3_S * (1.0 + 0.02 * unit.sample(&mut rng));
            let temp_c = 48.0 + 7.0 * (k as f64 / 10.0);
            out.push_str(&format!("{t:.4},{ps_psi:.2},{q_lpm:.5},{temp_c:.2}\n"));
            i += 1;
        }
    }
    out
}

fn read(text: &str) -> Log {
    read_log("leak.csv", text.as_bytes(), &ReadOptions::for_leakage_fit())
        .unwrap_or_else(|e| panic!("{e}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn recovers_table_c1_from_logs_with_plateaus() {
    for (i, (serial, r_slope, y_int)) in PUMPS.iter().enumerate() {
        let log = read(&plateau_log(*r_slope, *y_int, 200.0, i as u64));
        let options = LeakageFitOptions {
            // Leave the standby level out, as the thesis did.
            min_pressure_pa: 500.0 * PSI_PA,
            ..LeakageFitOptions::default()
        };
        let fit = fit_leakage(&log, &options).unwrap();
        println!(
            "pump {serial}: R_slope {:.4e} (true {r_slope:.3e}), y_int {:.4e} (true {y_int:.3e}), R² {:.5}",
            fit.r_slope_m3_s_pa, fit.y_int_m3_s, fit.r_squared
        );
        assert_eq!(fit.input, LeakageInput::Plateaus);
        assert_eq!(fit.levels.len(), 10, "{:?}", fit.levels);
        // Stated tolerances: R_slope within 1 %, y_int within 1 % of the largest flow.
        assert!(
            rel(fit.r_slope_m3_s_pa, *r_slope) < 0.01,
            "{serial}: {}",
            fit.r_slope_m3_s_pa
        );
        let q_max = r_slope * 2800.0 * PSI_PA + y_int;
        assert!(
            (fit.y_int_m3_s - y_int).abs() < 0.01 * q_max,
            "{serial}: {}",
            fit.y_int_m3_s
        );
        assert!(fit.r_squared > 0.999, "{}", fit.r_squared);
        for (k, level) in fit.levels.iter().enumerate() {
            let target = (1000.0 + 200.0 * k as f64) * PSI_PA;
            assert!(
                (level.pressure_pa - target).abs() < 2.0 * PSI_PA,
                "level {k}: {}",
                level.pressure_pa
            );
            // 10 s held, 0.5 s trimmed at each end, at 200 Hz: about 1800 samples.
            assert!(
                (1700..=1900).contains(&level.samples),
                "level {k}: {} samples",
                level.samples
            );
            let t = level.temperature_k.unwrap();
            assert!(t > 321.0 && t < 329.0, "{t}");
        }
        check_residuals(&fit);
    }
}

fn check_residuals(fit: &LeakageFit) {
    let n = fit.levels.len() as f64;
    let sum: f64 = fit.levels.iter().map(|l| l.residual_m3_s).sum();
    let rms = (fit
        .levels
        .iter()
        .map(|l| l.residual_m3_s.powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    assert!(
        sum.abs() < 1e-9 * fit.levels[0].flow_m3_s.abs() * n,
        "residuals sum to {sum}"
    );
    assert!((rms - fit.rmse_m3_s).abs() <= 1e-12 * rms.max(1e-30));
    for l in &fit.levels {
        let fitted = fit.r_slope_m3_s_pa * l.pressure_pa + fit.y_int_m3_s;
        assert!((l.flow_m3_s - fitted - l.residual_m3_s).abs() < 1e-18);
    }
}

/// One row per level, semicolon and decimal comma, no time column: read at 1 Hz as a table.
fn table(rows: &[(f64, f64)]) -> String {
    let mut out = String::from("Pump pressure (psi);Qcd_lpm;oil_temp_C\n");
    for (psi, lpm) in rows {
        out.push_str(&format!("{psi};{lpm:.6};50\n").replace('.', ","));
    }
    out
}

#[test]
fn recovers_the_line_exactly_from_a_clean_table() {
    for (serial, r_slope, y_int) in PUMPS {
        let rows: Vec<(f64, f64)> = (0..10)
            .map(|k| {
                let psi = 1000.0 + 200.0 * f64::from(k);
                (psi, (r_slope * psi * PSI_PA + y_int) * LPM_PER_M3_S)
            })
            .collect();
        let log = read(&table(&rows));
        assert!(log.warnings.iter().any(|w| w.contains("rows read as 1 Hz")));
        let fit = fit_leakage(&log, &LeakageFitOptions::default()).unwrap();
        assert_eq!(fit.input, LeakageInput::Table);
        assert_eq!(fit.levels.len(), 10);
        // Flows printed with 6 decimals in L/min: 1e-6 L/min is 1.7e-11 m³/s.
        assert!(
            rel(fit.r_slope_m3_s_pa, r_slope) < 1e-5,
            "{serial}: {}",
            fit.r_slope_m3_s_pa
        );
        assert!(
            (fit.y_int_m3_s - y_int).abs() < 1e-10,
            "{serial}: {}",
            fit.y_int_m3_s
        );
        assert!(fit.r_squared > 1.0 - 1e-9);
        assert_eq!(fit.levels[0].temperature_k, Some(323.15));
        check_residuals(&fit);
    }
}

#[test]
fn a_noisy_table_recovers_the_line_within_its_noise() {
    let (r_slope, y_int) = (PUMPS[0].1, PUMPS[0].2);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let noise = Normal::new(0.0, 0.005).unwrap();
    let rows: Vec<(f64, f64)> = (0..10)
        .map(|k| {
            let psi = 1000.0 + 200.0 * f64::from(k);
            let q = r_slope * psi * PSI_PA + y_int;
            (psi, q * LPM_PER_M3_S * (1.0 + noise.sample(&mut rng)))
        })
        .collect();
    let fit = fit_leakage(&read(&table(&rows)), &LeakageFitOptions::default()).unwrap();
    assert!(
        rel(fit.r_slope_m3_s_pa, r_slope) < 0.03,
        "{}",
        fit.r_slope_m3_s_pa
    );
    assert!(fit.r_squared > 0.99);
    assert!(fit.rmse_m3_s > 0.0);
}

#[test]
fn the_fit_serialises() {
    let rows = [(1000.0, 3.0), (1500.0, 4.5), (2000.0, 6.1)];
    let fit = fit_leakage(&read(&table(&rows)), &LeakageFitOptions::default()).unwrap();
    let json = serde_json::to_string(&fit).unwrap();
    assert_eq!(serde_json::from_str::<LeakageFit>(&json).unwrap(), fit);
    let options: LeakageFitOptions =
        serde_json::from_str(r#"{"input": "plateaus", "tolerance_pa": 2e5}"#).unwrap();
    assert_eq!(options.input, LeakageInput::Plateaus);
}

// ---------------------------------------------------------------------------------------------
// Errors

#[test]
fn too_few_levels() {
    let log = read(&table(&[(1000.0, 3.0), (2000.0, 6.0), (3000.0, 9.0)]));
    let options = LeakageFitOptions {
        min_pressure_pa: 1500.0 * PSI_PA,
        ..LeakageFitOptions::default()
    };
    let e = fit_leakage(&log, &options).unwrap_err();
    assert!(
        matches!(
            e,
            LeakageError::TooFewLevels {
                found: 2,
                needed: 3,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("2 pressure levels found; the fit needs at least 3"),
        "{e}"
    );

    // A long log holding one pressure: one plateau.
    let mut text = String::from("t [s],Ps [bar],Qcd [L/min]\n");
    for i in 0..2000 {
        text.push_str(&format!("{},{},{}\n", f64::from(i) * 0.01, 150, 5));
    }
    let e = fit_leakage(&read(&text), &LeakageFitOptions::default()).unwrap_err();
    assert!(
        matches!(e, LeakageError::TooFewLevels { found: 1, .. }),
        "{e}"
    );
}

#[test]
fn no_pressure_spread() {
    let log = read(&table(&[
        (1000.0, 3.0),
        (1000.0, 3.1),
        (1000.0, 2.9),
        (1000.0, 3.0),
    ]));
    let e = fit_leakage(&log, &LeakageFitOptions::default()).unwrap_err();
    assert!(matches!(e, LeakageError::NoPressureSpread { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("the fit needs a spread of at least 100000 Pa"),
        "{e}"
    );
}

#[test]
fn missing_channels() {
    let text = "t [s],Ps [psi],Pcp [psi],phi [deg]\n0,1,1,1\n1,1,1,1\n2,1,1,1\n";
    let options = ReadOptions {
        min_samples: 2,
        ..ReadOptions::default()
    };
    let log = read_log("step.csv", text.as_bytes(), &options).unwrap();
    let e = fit_leakage(&log, &LeakageFitOptions::default()).unwrap_err();
    assert_eq!(e, LeakageError::MissingChannel(Channel::CaseDrainFlow));
    assert_eq!(
        e.to_string(),
        "the log has no case-drain flow; the leakage fit needs pump pressure and case-drain flow"
    );
    let text = "t [s],Qcd [L/min]\n0,1\n1,1\n2,1\n";
    let options = ReadOptions {
        required: vec![Channel::CaseDrainFlow],
        ..ReadOptions::for_leakage_fit()
    };
    let log = read_log("q.csv", text.as_bytes(), &options).unwrap();
    let e = fit_leakage(&log, &LeakageFitOptions::default()).unwrap_err();
    assert_eq!(e, LeakageError::MissingChannel(Channel::Ps));
}

#[test]
fn a_flow_that_falls_with_pressure_is_no_leakage_line() {
    // Table rows (psi, L/min): 9, 6, 3 L/min at rising pressure.
    let log = read(&table(&[(1000.0, 9.0), (1500.0, 6.0), (2000.0, 3.0)]));
    let e = fit_leakage(&log, &LeakageFitOptions::default()).unwrap_err();
    match e {
        LeakageError::NonPositiveSlope { r_slope_m3_s_pa } => {
            // −6 L/min over 1000 psi.
            let want = -6.0 / 60_000.0 / (1000.0 * PSI_PA);
            assert!(rel(r_slope_m3_s_pa, want) < 1e-9, "{r_slope_m3_s_pa}");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn non_positive_flows() {
    let log = read(&table(&[(1000.0, 3.0), (1500.0, 0.0), (2000.0, 6.0)]));
    let e = fit_leakage(&log, &LeakageFitOptions::default()).unwrap_err();
    assert!(
        matches!(e, LeakageError::NonPositiveFlow { level: 2, .. }),
        "{e}"
    );
    assert!(
        e.to_string().starts_with(
            "level 2 (at 10342136 Pa) has a case-drain flow of 0 m³/s; expected a positive flow"
        ),
        "{e}"
    );
}

#[test]
fn bad_options() {
    let log = read(&table(&[(1000.0, 3.0), (1500.0, 4.5), (2000.0, 6.0)]));
    for (options, name) in [
        (
            LeakageFitOptions {
                tolerance_pa: 0.0,
                ..Default::default()
            },
            "tolerance_pa",
        ),
        (
            LeakageFitOptions {
                smoothing_s: f64::NAN,
                ..Default::default()
            },
            "smoothing_s",
        ),
        (
            LeakageFitOptions {
                min_levels: 1,
                ..Default::default()
            },
            "min_levels",
        ),
    ] {
        let e = fit_leakage(&log, &options).unwrap_err();
        assert!(
            matches!(e, LeakageError::BadOption { name: n, .. } if n == name),
            "{e}"
        );
        assert!(
            e.to_string().starts_with(&format!("option {name} = ")),
            "{e}"
        );
    }
}
