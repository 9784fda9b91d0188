//! Test intervals read at the pump type's fleet (`estimator::spread`): a spread calibration on
//! simulated rig tests, then held-out fleets of the rig's `typical` and `harsh` pumps, each
//! scored as one type's fleet. Small numbers, so it checks the direction of things; the
//! coverage figures are `examples/fleet_spread.rs`'s.

use pumpwatch_core::assessment::{
    AnalysisConfig, IntervalBasis, ServiceLimit, analyse, assess, assess_in_fleet,
};
use pumpwatch_core::dataset::{DatasetConfig, generate};
use pumpwatch_core::estimator::{
    Artifact, Estimator, FleetSpread, LogCalibration, Recipe, StepEstimator, train,
};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::log::{ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit, RigConfig};
use pumpwatch_core::trial::{SpreadConfig, TrialConfig, calibrate_spread, run_in_fleet};
use std::sync::atomic::AtomicBool;

/// The default recipe's estimator on `samples` samples of its nuisance set (no nominal branch:
/// small sets do not need it), and the set's config.
fn small_default(samples: usize) -> (DatasetConfig, Estimator) {
    let no = AtomicBool::new(false);
    let recipe = Recipe::recommended(&Signal::ALL);
    let mut setup = recipe.dataset(samples, 5);
    setup.nominal_samples = 0;
    let ds = generate(&setup, &|_| {}, &no).unwrap();
    let est = train(&ds, &recipe.train_config(), &|_| {}, &no).unwrap();
    (setup, est)
}

#[test]
fn the_fleet_interval_follows_how_far_the_fleet_is_from_the_model() {
    let no = AtomicBool::new(false);
    let (setup, est) = small_default(800);
    let params = PumpParams::default();
    let config = SpreadConfig {
        // Half the rig's typical spread, and its harsh one.
        scales: vec![0.5, 2.0],
        tests_per_scale: 24,
        min_pumps: 10,
        ..SpreadConfig::default()
    };
    let calibration = calibrate_spread(&est, &params, &setup, &config, &|_, _| {}, &no).unwrap();
    let (near, far) = (&calibration.points[0], &calibration.points[1]);
    println!("{:?}", calibration.points);
    assert!(far.median_distance > 3.0 * near.median_distance);
    assert!(far.half_width > near.half_width);

    // Each level's held-out logs as one fleet.
    let fleet = |level: Mismatch| {
        let mut trial = TrialConfig {
            logs: 24,
            seed: 40_000,
            ..TrialConfig::default()
        };
        trial.rig.mismatch = level;
        let report = run_in_fleet(&est, &calibration, &params, &trial, &|_, _| {}, &no).unwrap();
        report.fleet_coverage(&calibration).expect("a fleet")
    };
    let (typical, typical_coverage) = fleet(Mismatch::Typical);
    let (harsh, harsh_coverage) = fleet(Mismatch::Harsh);
    println!("typical {typical:?} {typical_coverage}, harsh {harsh:?} {harsh_coverage}");
    assert!(harsh.fleet.median_distance > 2.0 * typical.fleet.median_distance);
    assert!(typical.half_width < harsh.half_width);
    // Narrower for the careful fleet than the one width the estimator states for any pump.
    assert!(typical.half_width < est.interval_half_width);
    assert!(typical_coverage >= 0.8 && harsh_coverage >= 0.75);

    // The artifact keeps it (hashed), and the assessment takes the fleet's interval.
    let artifact = Artifact::Pca(est.clone())
        .with_spread_calibration(calibration.clone())
        .unwrap();
    let loaded = Artifact::from_json(&artifact.to_json()).unwrap();
    assert_eq!(loaded.spread_calibration(), Some(&calibration));
    let tampered = artifact
        .to_json()
        .replacen("\"min_pumps\":10", "\"min_pumps\":1", 1);
    assert!(Artifact::from_json(&tampered).is_err());
    let log = rig::run(&RigConfig {
        r_slope_factor: 0.9,
        seed: 41_000,
        steps: 2,
        ..RigConfig::default()
    })
    .unwrap()
    .to_csv(DaqDialect::Comma, PressureUnit::Psi);
    let read = read_log("one.csv", log.as_bytes(), &ReadOptions::default()).unwrap();
    let analysis = analyse(&read, &params, &loaded.grid(), &AnalysisConfig::default()).unwrap();
    let distance = loaded.test_distance(&analysis.windows).expect("a distance");
    assert!(distance.is_finite() && distance >= 0.0);
    let limit = ServiceLimit::default();
    let own = assess(&loaded, &analysis, &params, &limit).unwrap();
    assert_eq!(own.interval_basis, IntervalBasis::SimulatedOnly);
    let small = FleetSpread::of(&[distance; 9]).unwrap();
    assert_eq!(
        loaded.fleet_interval(&small),
        None,
        "9 pumps are fewer than 10"
    );
    let interval = loaded.fleet_interval(&typical.fleet).unwrap();
    let a = assess_in_fleet(&loaded, &analysis, &params, &limit, None, Some(&interval)).unwrap();
    assert_eq!(a.interval_basis, IntervalBasis::FleetSpread);
    assert_eq!(a.leakage_factor, own.leakage_factor);
    assert!((a.upper - a.lower - 2.0 * typical.half_width).abs() < 1e-12);
    // Calibrated on labelled logs, the type's own interval goes first.
    let errors: Vec<f64> = (0..20).map(|i| 0.002 * f64::from(i) - 0.02).collect();
    let calibrated = loaded
        .with_log_calibration(LogCalibration::from_errors(&errors, 0.9, "test".into()).unwrap());
    assert_eq!(calibrated.fleet_interval(&typical.fleet), None);
}

#[test]
fn a_family_the_rig_cannot_draw_is_refused_before_any_simulation() {
    let no = AtomicBool::new(false);
    let (setup, est) = small_default(300);
    let simulated = std::sync::atomic::AtomicUsize::new(0);
    for (scales, expected) in [
        (vec![0.5, 9.0], "spread.bulk_modulus_half_width"),
        (vec![1.0, 0.5], "positive and increasing"),
    ] {
        let config = SpreadConfig {
            scales,
            tests_per_scale: 10,
            ..SpreadConfig::default()
        };
        let progress = |_: usize, _: usize| {
            simulated.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let e = calibrate_spread(
            &est,
            &PumpParams::default(),
            &setup,
            &config,
            &progress,
            &no,
        )
        .unwrap_err();
        assert!(e.to_string().contains(expected), "{e}");
    }
    assert_eq!(simulated.into_inner(), 0, "nothing simulated");
}
