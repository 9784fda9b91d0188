//! The default estimator's interval read at its type's fleet (`estimator::spread`): a spread
//! calibration made on simulated rig tests (`trial::calibrate_spread`, seeds 100000…), then
//! each held-out set of rig logs scored as one type's fleet — its median prior distance, the
//! half-width there, the coverage — and, to see how many pumps a fleet needs, the same with the
//! median of its first 10 and 20 pumps.
//! `cargo run --release -p pumpwatch-core --example fleet_spread` (about 6 min on 2 cores)
//!
//! Environment: `TESTS` (simulated tests per scale, 200), `SCALES` (0.25,0.5,0.75,1,1.25).
use pumpwatch_core::dataset::DatasetConfig;
use pumpwatch_core::estimator::{FleetSpread, Recipe, StepEstimator};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::Mismatch;
use pumpwatch_core::trial::{SpreadConfig, TrialConfig, calibrate_spread, run_in_fleet};
use std::sync::atomic::AtomicBool;

mod common;
use common::{default_estimator, env};

fn main() {
    let (_, est) = default_estimator();
    let params = PumpParams::default();
    let setup = Recipe::recommended(&Signal::ALL).dataset(3000, DatasetConfig::default().seed);
    let no = AtomicBool::new(false);
    let config = SpreadConfig {
        tests_per_scale: env("TESTS", 200),
        scales: env("SCALES", "0.25,0.5,0.75,1,1.25".to_string())
            .split(',')
            .map(|s| s.parse().expect("a scale"))
            .collect(),
        ..SpreadConfig::default()
    };
    let calibration =
        calibrate_spread(&est, &params, &setup, &config, &|_, _| {}, &no).expect("a calibration");
    println!("{}\n", calibration.description);
    println!("| scale | tests | median distance (–) | 90 % half-width (–) |\n|---|---|---|---|");
    for p in &calibration.points {
        println!(
            "| {} | {} | {:.2} | {:.3} |",
            p.scale, p.tests, p.median_distance, p.half_width
        );
    }
    println!(
        "\n| mismatch | seeds | tests | fleet median distance (–) | half-width (–) | coverage | fixed interval's coverage | the set's own 90th / 95th percentile of \\|error\\| (–) | from the first 10 / 20 pumps: half-width, coverage |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for level in [Mismatch::Typical, Mismatch::Harsh] {
        for (seed, logs) in [
            (40_000u64, 50usize),
            (10_000, 100),
            (20_000, 100),
            (30_000, 100),
        ] {
            let mut trial = TrialConfig {
                logs,
                seed,
                ..TrialConfig::default()
            };
            trial.rig.mismatch = level;
            let report = run_in_fleet(&est, &calibration, &params, &trial, &|_, _| {}, &no)
                .expect("the distance's fit");
            let (interval, coverage) = report.fleet_coverage(&calibration).expect("a fleet");
            let errors = report.errors();
            let cover = |h: f64| {
                100.0 * errors.iter().filter(|e| e.abs() <= h).count() as f64 / errors.len() as f64
            };
            let first = |n: usize| {
                let d: Vec<f64> = report
                    .logs
                    .iter()
                    .filter_map(|l| l.distance)
                    .take(n)
                    .collect();
                let h = calibration.half_width_at(FleetSpread::of(&d).unwrap().median_distance);
                format!("±{h:.3}, {:.0} %", cover(h))
            };
            let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
            abs.sort_by(f64::total_cmp);
            let percentile =
                |p: f64| abs[((p * abs.len() as f64).ceil() as usize).clamp(1, abs.len()) - 1];
            println!(
                "| {level:?} | {seed}–{} | {} | {:.2} | ±{:.3} | {:.0} % | {:.0} % | {:.3} / {:.3} | {} / {} |",
                seed + logs as u64 - 1,
                errors.len(),
                interval.fleet.median_distance,
                interval.half_width,
                100.0 * coverage,
                100.0 * report.coverage,
                percentile(0.9),
                percentile(0.95),
                first(10),
                first(20),
            );
        }
    }
    let _ = est.grid();
}
