//! Oil temperature in the steady-state leakage fit: the rig's leakage test with the oil warming
//! over the log, fitted plain and normalised to a reference temperature (`core/src/oil.rs`,
//! `core/src/leakage.rs`, `core/src/rig.rs`).

use pumpwatch_core::leakage::{LeakageFit, LeakageFitOptions, LeakageWarning, fit_leakage};
use pumpwatch_core::log::{Log, ReadOptions, read_log};
use pumpwatch_core::oil::{CELSIUS_ZERO_K, IsoVg, Oil};
use pumpwatch_core::params::R_SLOPE_MEDIAN_M3_S_PA;
use pumpwatch_core::rig::{LeakageTestConfig, OilTemperature, run_leakage_test};

/// The thesis's oil (Table A.1: ISO VG 68), of a typical mineral-oil VI of 100.
fn oil() -> Oil {
    Oil::from_iso_vg(IsoVg::Vg68, 100.0).unwrap()
}

const T_REF_K: f64 = 50.0 + CELSIUS_ZERO_K;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The normalised fit's R_slope within `tolerance` (relative) of the rig's truth.
fn assert_r_slope_near(got_m3_s_pa: f64, truth_m3_s_pa: f64, tolerance: f64) {
    assert!(
        rel(got_m3_s_pa, truth_m3_s_pa) < tolerance,
        "R_slope {got_m3_s_pa} vs the rig's {truth_m3_s_pa}"
    );
}

/// The rig's leakage test (10 levels 1000–2800 psi, 10 s each, 200 Hz, 2 % flow noise) with
/// the oil from `start_c` to `end_c`, written as CSV and read back.
fn rig_log(start_c: f64, end_c: f64, seed: u64) -> (Log, pumpwatch_core::rig::LeakageTestLog) {
    let config = LeakageTestConfig {
        seed,
        oil_temperature: Some(OilTemperature {
            oil: oil(),
            reference_temperature_k: T_REF_K,
            start_k: start_c + CELSIUS_ZERO_K,
            end_k: end_c + CELSIUS_ZERO_K,
        }),
        ..LeakageTestConfig::default()
    };
    let rig = run_leakage_test(&config).unwrap();
    let csv = rig.to_csv();
    let log = read_log("leak.csv", csv.as_bytes(), &ReadOptions::for_leakage_fit())
        .unwrap_or_else(|e| panic!("{e}"));
    (log, rig)
}

fn with_oil() -> LeakageFitOptions {
    LeakageFitOptions {
        oil: Some(oil()),
        reference_temperature_k: T_REF_K,
        ..LeakageFitOptions::default()
    }
}

fn print_fit(label: &str, fit: &LeakageFit) {
    let t = fit.temperature.as_ref().unwrap();
    println!(
        "{label}: plain R_slope {:.4e} R² {:.4}; normalised R_slope {:.4e} (true {R_SLOPE_MEDIAN_M3_S_PA:.4e}, {:+.2} %) y_int {:.3e} R² {:.5}; {:.1}–{:.1} °C",
        fit.r_slope_m3_s_pa,
        fit.r_squared,
        t.r_slope_m3_s_pa,
        100.0 * (t.r_slope_m3_s_pa / R_SLOPE_MEDIAN_M3_S_PA - 1.0),
        t.y_int_m3_s,
        t.r_squared,
        t.temperature_range_k.0 - CELSIUS_ZERO_K,
        t.temperature_range_k.1 - CELSIUS_ZERO_K,
    );
    for b in &t.bands {
        if let Some(f) = &b.fit {
            println!(
                "  band {:.0}–{:.0} °C ({} levels, mean {:.1} °C): plain R_slope {:.4e} R² {:.4}; normalised {:.4e} R² {:.5}",
                b.lower_k - CELSIUS_ZERO_K,
                b.upper_k - CELSIUS_ZERO_K,
                b.levels.len(),
                b.mean_temperature_k - CELSIUS_ZERO_K,
                f.r_slope_m3_s_pa,
                f.r_squared,
                f.normalised_r_slope_m3_s_pa,
                f.normalised_r_squared
            );
        }
    }
}

#[test]
fn a_warming_log_fits_only_when_normalised() {
    let (log, rig) = rig_log(20.0, 62.0, 7);
    // 10 levels over 42 K leave 2–3 levels in a 10 K band, too few for most: bands of 15 K.
    let options = LeakageFitOptions {
        temperature_band_k: 15.0,
        ..with_oil()
    };
    let fit = fit_leakage(&log, &options).unwrap();
    print_fit("20 → 62 °C", &fit);
    assert_eq!(fit.levels.len(), 10);
    let t = fit.temperature.as_ref().unwrap();
    // The plain line mixes an 8× change of viscosity (214 mm²/s at 20 °C, 27 at 62 °C): a
    // convex curve fitted by a line. Without noise its R² is 0.927 — not the 0.65 of the issue's
    // bench (whose last levels also diverged), but a slope twice the pump's at 50 °C and
    // residuals a hundred times the noise.
    assert!(fit.r_squared < 0.95, "plain R² {}", fit.r_squared);
    assert!(fit.r_slope_m3_s_pa > 1.8 * rig.truth.r_slope_m3_s_pa);
    assert!(
        fit.rmse_m3_s > 20.0 * t.rmse_m3_s,
        "{} vs {}",
        fit.rmse_m3_s,
        t.rmse_m3_s
    );
    // Normalised: a line again, with the rig's conductance at 50 °C within 2 % (2 % flow noise
    // per sample, averaged over 1800 samples per level; the level's mean temperature stands for a
    // hold over which the oil warms 0.9 K).
    assert!(t.r_squared >= 0.999, "normalised R² {}", t.r_squared);
    assert_r_slope_near(t.r_slope_m3_s_pa, rig.truth.r_slope_m3_s_pa, 0.02);
    assert!(
        (t.y_int_m3_s - rig.truth.y_int_m3_s).abs() < 0.02 * fit.levels[9].flow_m3_s,
        "y_int {}",
        t.y_int_m3_s
    );
    // Each level's normalised flow is on the reference line.
    for (l, n) in fit.levels.iter().zip(&t.levels) {
        let q_ref = t.r_slope_m3_s_pa * l.pressure_pa + t.y_int_m3_s;
        assert!((n.flow_m3_s - q_ref - n.residual_m3_s).abs() < 1e-15);
        assert!(n.residual_m3_s.abs() < 0.02 * q_ref, "{n:?}");
    }
    // Bands of 15 K about 50 °C: the measured slope rises with temperature (and, with the
    // oil warming 4 K a level, still mixes temperature into each band's slope); normalised,
    // every band recovers the pump.
    let fitted: Vec<_> = t.bands.iter().filter_map(|b| b.fit.as_ref()).collect();
    assert!(fitted.len() >= 2, "{:?}", t.bands);
    for w in fitted.windows(2) {
        assert!(w[1].r_slope_m3_s_pa > w[0].r_slope_m3_s_pa);
    }
    for f in &fitted {
        assert!(
            rel(f.normalised_r_slope_m3_s_pa, rig.truth.r_slope_m3_s_pa) < 0.02,
            "{f:?}"
        );
    }
}

/// A test-stand recording as the issue's: the pressure cycled up, down and up again through the
/// thesis's ten levels while the oil warms from 20 to 62 °C (28 holds of 10 s). The same pressure
/// is held cold and hot, so one line through all of it fits badly — the situation where a
/// trend of plain fits is noise.
#[test]
fn a_cycled_log_that_warms_fits_a_line_only_when_normalised() {
    let psi = |p: f64| p * pumpwatch_core::log::PSI_PA;
    let up: Vec<f64> = (0..10)
        .map(|k| psi(1000.0 + 200.0 * f64::from(k)))
        .collect();
    let down: Vec<f64> = up.iter().rev().skip(1).copied().collect();
    let again: Vec<f64> = up.iter().skip(1).copied().collect();
    let levels_pa: Vec<f64> = up.iter().chain(&down).chain(&again).copied().collect();
    assert_eq!(levels_pa.len(), 28);
    let config = LeakageTestConfig {
        seed: 11,
        levels_pa,
        oil_temperature: Some(OilTemperature {
            oil: oil(),
            reference_temperature_k: T_REF_K,
            start_k: 20.0 + CELSIUS_ZERO_K,
            end_k: 62.0 + CELSIUS_ZERO_K,
        }),
        ..LeakageTestConfig::default()
    };
    let rig = run_leakage_test(&config).unwrap();
    let log = read_log(
        "cycled.csv",
        rig.to_csv().as_bytes(),
        &ReadOptions::for_leakage_fit(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let options = LeakageFitOptions {
        temperature_band_k: 15.0,
        ..with_oil()
    };
    let fit = fit_leakage(&log, &options).unwrap();
    print_fit("cycled, 20 → 62 °C", &fit);
    assert_eq!(fit.levels.len(), 28, "every hold is a level");
    let t = fit.temperature.as_ref().unwrap();
    assert!(fit.r_squared < 0.8, "plain R² {}", fit.r_squared);
    assert!(t.r_squared >= 0.95, "normalised R² {}", t.r_squared);
    assert_r_slope_near(t.r_slope_m3_s_pa, rig.truth.r_slope_m3_s_pa, 0.02);
}

#[test]
fn without_the_oil_a_warming_log_warns_and_fits_as_before() {
    let (log, _) = rig_log(20.0, 62.0, 7);
    let plain = fit_leakage(&log, &LeakageFitOptions::default()).unwrap();
    let normalised = fit_leakage(&log, &with_oil()).unwrap();
    assert!(plain.temperature.is_none());
    assert!(matches!(
        plain.warnings.as_slice(),
        [LeakageWarning::MixedTemperatures { min_k, max_k }] if max_k - min_k > 30.0
    ));
    let text = plain.warnings[0].to_string();
    assert!(text.contains("give the oil"), "{text}");
    // The measured fit is the same with and without the oil.
    assert_eq!(plain.r_slope_m3_s_pa, normalised.r_slope_m3_s_pa);
    assert_eq!(plain.y_int_m3_s, normalised.y_int_m3_s);
    assert_eq!(plain.levels, normalised.levels);
    assert!(normalised.warnings.is_empty());
    // Serialised: no temperature section without the oil, the warning tagged.
    let json = serde_json::to_value(&plain).unwrap();
    assert!(json.get("temperature").is_none());
    assert_eq!(json["warnings"][0]["kind"], "mixed_temperatures");
    let back: LeakageFit =
        serde_json::from_value(serde_json::to_value(&normalised).unwrap()).unwrap();
    assert_eq!(back, normalised);
}

#[test]
fn one_pump_at_30_50_70_c_agrees_once_normalised() {
    let mut plain = Vec::new();
    let mut normalised = Vec::new();
    for (k, t_c) in [30.0, 50.0, 70.0].into_iter().enumerate() {
        let (log, rig) = rig_log(t_c, t_c, 100 + k as u64);
        let fit = fit_leakage(&log, &with_oil()).unwrap();
        print_fit(&format!("{t_c} °C"), &fit);
        let t = fit.temperature.as_ref().unwrap();
        // A constant temperature: both lines are lines, and the levels make one band.
        assert!(fit.r_squared > 0.999 && t.r_squared > 0.999);
        assert_eq!(t.bands.len(), 1, "{:?}", t.bands);
        assert!(rel(t.r_slope_m3_s_pa, rig.truth.r_slope_m3_s_pa) < 0.01);
        plain.push(fit.r_slope_m3_s_pa);
        normalised.push(t.r_slope_m3_s_pa);
    }
    println!("plain {plain:?}, normalised {normalised:?}");
    // Measured, the slope grows severalfold from 30 to 70 °C ...
    assert!(plain[2] > 3.0 * plain[0], "{plain:?}");
    // ... normalised to 50 °C the three agree within 2 %.
    let (lo, hi) = normalised
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    assert!(hi / lo - 1.0 < 0.02, "{normalised:?}");
}

#[test]
fn the_rig_without_a_temperature_writes_no_temperature() {
    let rig = run_leakage_test(&LeakageTestConfig::default()).unwrap();
    assert!(rig.temperature_k.is_none());
    let csv = rig.to_csv();
    assert!(!csv.contains("Temperature"));
    let log = read_log("leak.csv", csv.as_bytes(), &ReadOptions::for_leakage_fit()).unwrap();
    let fit = fit_leakage(&log, &with_oil()).unwrap();
    assert!(fit.temperature.is_none());
    assert_eq!(fit.warnings, [LeakageWarning::NoTemperature]);
    assert!(rel(fit.r_slope_m3_s_pa, R_SLOPE_MEDIAN_M3_S_PA) < 0.01);
    // Deterministic per seed.
    assert_eq!(
        run_leakage_test(&LeakageTestConfig::default()).unwrap(),
        rig
    );
}

/// The estimator for the step tests below: the recommended one of `docs/assessment.md`
/// (`Recipe::recommended`: trained on pumps that vary as real ones do, with local experts).
fn step_estimator() -> &'static pumpwatch_core::estimator::Estimator {
    use pumpwatch_core::dataset::generate;
    use pumpwatch_core::estimator::{Recipe, train};
    use pumpwatch_core::grid::Signal;
    use std::sync::OnceLock;
    use std::sync::atomic::AtomicBool;
    static EST: OnceLock<pumpwatch_core::estimator::Estimator> = OnceLock::new();
    EST.get_or_init(|| {
        let no = AtomicBool::new(false);
        let recipe = Recipe::recommended(&Signal::ALL);
        let ds = generate(&recipe.dataset(2000, 1), &|_| {}, &no).unwrap();
        train(&ds, &recipe.train_config(), &|_| {}, &no).unwrap()
    })
}

/// A step test of one pump (seed 31, leakage factor 0.8 at 50 °C) with the oil at `t_c`,
/// through CSV and the reader, assessed with the type's oil.
fn step_test_at(
    t_c: f64,
    mismatch: pumpwatch_core::rig::Mismatch,
) -> (
    pumpwatch_core::assessment::Assessment,
    pumpwatch_core::rig::RigLog,
) {
    use pumpwatch_core::assessment::{
        AnalysisConfig, OilReference, ServiceLimit, analyse, assess_with_oil,
    };
    use pumpwatch_core::params::PumpParams;
    use pumpwatch_core::rig::{DaqDialect, PressureUnit, RigConfig, run};
    let rig = run(&RigConfig {
        r_slope_factor: 0.8,
        seed: 31,
        steps: 4,
        sample_rate_hz: 5_000.0,
        mismatch,
        oil_temperature: Some(OilTemperature::constant(
            oil(),
            T_REF_K,
            t_c + CELSIUS_ZERO_K,
        )),
        ..RigConfig::default()
    })
    .unwrap();
    let csv = rig.to_csv(DaqDialect::Comma, PressureUnit::Bar);
    let log = read_log("step.csv", csv.as_bytes(), &ReadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let est = step_estimator();
    let params = PumpParams::default();
    let analysis = analyse(&log, &params, &est.grid, &AnalysisConfig::default()).unwrap();
    let reference = OilReference {
        oil: oil(),
        reference_temperature_k: T_REF_K,
    };
    let a = assess_with_oil(
        est,
        &analysis,
        &params,
        &ServiceLimit::default(),
        Some(&reference),
    )
    .unwrap();
    (a, rig)
}

#[test]
fn a_step_test_log_carries_its_oil_temperature_and_the_leakage_is_normalised() {
    use pumpwatch_core::rig::Mismatch;
    // A pump as real ones are (`typical`): the nominal pump, which no real one is, reads about
    // 0.03 high with the recommended estimator, 0.07 once the oil's 70 °C doubles it.
    let (a, rig) = step_test_at(70.0, Mismatch::Typical);
    // The rig's pump leaks more in thinner oil: the truth at 70 °C is 0.8·ν(50)/ν(70).
    let truth_at_70 = 0.8 * rig.truth.conductance_factor;
    assert!(
        rig.truth.conductance_factor > 1.8,
        "{}",
        rig.truth.conductance_factor
    );
    let n = a.normalised.expect("the log has a temperature channel");
    assert!(
        (n.temperature_k - (70.0 + CELSIUS_ZERO_K)).abs() < 0.05,
        "{n:?}"
    );
    assert!(
        (a.leakage_factor - truth_at_70).abs() < 0.05,
        "{} vs {truth_at_70}",
        a.leakage_factor
    );
    assert!((n.leakage_factor - 0.8).abs() < 0.03, "{n:?}");
    assert!((n.viscosity_ratio * rig.truth.conductance_factor - 1.0).abs() < 1e-3);
    // The class is judged at the reference temperature.
    assert_eq!(a.class, a.limit.classify(n.case_drain_at_reference_m3_s));

    // Without the type's oil: as measured, no normalisation, no warning.
    let plain = pumpwatch_core::assessment::assess(
        step_estimator(),
        &pumpwatch_core::assessment::analyse(
            &read_log(
                "step.csv",
                rig.to_csv(
                    pumpwatch_core::rig::DaqDialect::Tab,
                    pumpwatch_core::rig::PressureUnit::Mpa,
                )
                .as_bytes(),
                &ReadOptions::default(),
            )
            .unwrap(),
            &pumpwatch_core::params::PumpParams::default(),
            &step_estimator().grid,
            &pumpwatch_core::assessment::AnalysisConfig::default(),
        )
        .unwrap(),
        &pumpwatch_core::params::PumpParams::default(),
        &pumpwatch_core::assessment::ServiceLimit::default(),
    )
    .unwrap();
    // No oil warning; an interval that spans two classes may still say so (inconclusive).
    assert!(plain.normalised.is_none());
    assert!(
        plain.warnings.iter().all(|w| matches!(
            w,
            pumpwatch_core::assessment::AssessmentWarning::Inconclusive { .. }
        )) && plain.class_decided == plain.warnings.is_empty(),
        "{:?}",
        plain.warnings
    );
}

#[test]
fn one_pump_step_tested_at_30_to_70_c_gives_one_leakage_once_normalised() {
    use pumpwatch_core::rig::Mismatch;
    let mut results = Vec::new();
    for mismatch in [Mismatch::None, Mismatch::Typical] {
        let mut measured = Vec::new();
        let mut normalised = Vec::new();
        let mut half_widths = Vec::new();
        for t_c in [30.0, 40.0, 50.0, 60.0, 70.0] {
            let (a, _) = step_test_at(t_c, mismatch);
            let n = a.normalised.unwrap();
            println!(
                "{mismatch:?} {t_c} °C: measured {:.3}, normalised {:.3} [{:.3}, {:.3}]",
                a.leakage_factor, n.leakage_factor, n.lower, n.upper
            );
            measured.push(a.leakage_factor);
            normalised.push(n.leakage_factor);
            half_widths.push((n.upper - n.lower) / 2.0);
        }
        let spread = |v: &[f64]| {
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        // The half-width of the test at the reference temperature (50 °C): a test in colder oil
        // measures a smaller leakage, whose error grows by ν(T)/ν(T_ref) when normalised, and
        // its interval with it.
        let half = half_widths[2];
        println!(
            "{mismatch:?}: measured spread {:.3}, normalised spread {:.3}, half-width at 50 °C {half:.3}",
            spread(&measured),
            spread(&normalised)
        );
        // Measured, the leakage more than triples from 30 to 70 °C; normalised, it moves less
        // than the reference test's half-width.
        assert!(measured[4] > 3.0 * measured[0], "{measured:?}");
        results.push((mismatch, spread(&normalised), half, spread(&measured)));
    }
    // Normalised, the estimate of one pump moves less than the reference test's half-width at
    // both levels, and normalising removes all but a twentieth of the temperature's effect. A
    // colder test's error is multiplied by ν(T)/ν(50 °C) when normalised (≈ 2.5 at 30 °C), so a
    // pump the estimator reads off by a few hundredths spreads the most across temperatures.
    for (mismatch, spread, half, measured_spread) in results {
        assert!(spread < half, "{mismatch:?}: spread {spread} vs ±{half}");
        assert!(
            spread < measured_spread / 20.0,
            "{mismatch:?}: normalised spread {spread} vs measured {measured_spread}"
        );
    }
}
