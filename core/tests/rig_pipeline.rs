//! The whole path on virtual-rig logs (rig → CSV bytes → reader → filter, steps, windows →
//! estimator trained on simulated data with noise augmentation → the test's estimate), scored
//! against the rig's truth: the log issue's acceptance.

use pumpwatch_core::dataset::{Dataset, DatasetConfig, generate};
use pumpwatch_core::estimator::{Estimator, NoiseConfig, TrainConfig, train};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::Mismatch;
use pumpwatch_core::trial::{self, TrialConfig, TrialReport};
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;

fn estimator(signals: &[Signal]) -> Estimator {
    static DS: OnceLock<Dataset> = OnceLock::new();
    let ds = DS.get_or_init(|| {
        generate(&DatasetConfig::default(), &|_| {}, &AtomicBool::new(false)).unwrap()
    });
    train(
        ds,
        &TrainConfig {
            signals: signals.to_vec(),
            noise: Some(NoiseConfig::default()),
            ..TrainConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )
    .unwrap()
}

fn score(est: &Estimator, config: &TrialConfig) -> TrialReport {
    let r = trial::run(
        est,
        &PumpParams::default(),
        config,
        &|_, _| {},
        &AtomicBool::new(false),
    );
    for l in &r.logs {
        println!(
            "seed {} Y {:.3}: {:?} {:?}, {} of {} steps {}",
            l.seed,
            l.truth,
            l.estimate,
            l.interval,
            l.steps_used,
            l.steps_found,
            l.error.as_deref().unwrap_or("")
        );
    }
    r
}

#[test]
fn fifty_typical_rig_logs_meet_the_acceptance_bar() {
    // Calibrate the test-level interval on 40 rig logs of other seeds, then score 50 held-out.
    let est = estimator(&Signal::ALL);
    let calibration_logs = TrialConfig {
        logs: 40,
        seed: 20_000,
        ..TrialConfig::default()
    };
    let cal = score(&est, &calibration_logs)
        .calibration(0.9, "40 rig logs, typical".into())
        .unwrap();
    println!("calibration: {cal:?}");
    let est = est.with_log_calibration(cal);
    let s = score(&est, &TrialConfig::default());
    println!(
        "typical, all three: RMSE {:.4}, bias {:.4}, coverage {:.2}, failures {}",
        s.rmse, s.bias, s.coverage, s.failures
    );
    assert_eq!(s.failures, 0);
    assert!(
        s.logs.iter().all(|l| l.steps_used == 4),
        "every rising step is usable"
    );
    assert!(s.rmse <= 0.15, "RMSE {}", s.rmse);
    assert!(
        (0.80..=0.98).contains(&s.coverage),
        "coverage {}",
        s.coverage
    );
}

#[test]
fn a_log_without_a_load_step_says_so() {
    use pumpwatch_core::assessment::{AnalysisConfig, ServiceLimit, analyse, assess};
    use pumpwatch_core::log::{ReadOptions, read_log};
    let est = estimator(&[Signal::Ps]);
    let mut text = String::from("t [s],Ps [MPa],Pcp [MPa],Swash [deg]\n");
    for i in 0..10_000 {
        text.push_str(&format!("{:.4},10.0,6.0,9.0\n", f64::from(i) / 5000.0));
    }
    let log = read_log("flat.csv", text.as_bytes(), &ReadOptions::default()).unwrap();
    let params = PumpParams::default();
    let analysis = analyse(&log, &params, &est.grid, &AnalysisConfig::default()).unwrap();
    let err = assess(&est, &analysis, &params, &ServiceLimit::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "flat.csv: no load step found: P_s never rose by at least 2 MPa and held for the \
         detection's quiet time"
    );
}

#[test]
fn mismatch_levels_and_signal_sets_order_as_expected() {
    let all = estimator(&Signal::ALL);
    let config = |mismatch| TrialConfig {
        logs: 20,
        rig: pumpwatch_core::rig::RigConfig {
            mismatch,
            ..TrialConfig::default().rig
        },
        ..TrialConfig::default()
    };
    let none = score(&all, &config(Mismatch::None));
    let typical = score(&all, &config(Mismatch::Typical));
    let harsh = score(&all, &config(Mismatch::Harsh));
    let pressures = score(
        &estimator(&[Signal::Ps, Signal::Pcp]),
        &config(Mismatch::Typical),
    );
    let phi = score(&estimator(&[Signal::Phi]), &config(Mismatch::Typical));
    println!(
        "RMSE all three: none {:.4}, typical {:.4}, harsh {:.4}; typical {{Ps, Pcp}} {:.4}, {{phi}} {:.4}",
        none.rmse, typical.rmse, harsh.rmse, pressures.rmse, phi.rmse
    );
    assert!(none.rmse < typical.rmse && typical.rmse < harsh.rmse);
    // Thesis: pressures only about twice the error of all three.
    assert!(pressures.rmse > typical.rmse);
}
