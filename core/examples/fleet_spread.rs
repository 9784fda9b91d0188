//! The default estimator's interval read at its type's fleet (`estimator::spread`): a spread
//! calibration made on simulated rig tests (`trial::calibrate_spread`, seeds 100000…), then
//! each held-out set of rig logs scored as one type's fleet — its median prior distance, the
//! half-width there, the coverage — and, to see how many pumps a fleet needs, the same with the
//! median of its first 10 and 20 pumps.
//! `cargo run --release -p pumpwatch-core --example fleet_spread` (about 6 min on 2 cores)
//!
//! Environment: `TESTS` (simulated tests per position, 200), `FAMILY` (`rig`: through
//! `typical` and `harsh`, the default; or `harsh` or `typical` scaled), `SCALES` (the positions,
//! 0.5,1,1.5,2,2.5).
use pumpwatch_core::dataset::DatasetConfig;
use pumpwatch_core::estimator::{FleetSpread, Recipe, StepEstimator};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{Mismatch, SpreadFamily};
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
        family: match env("FAMILY", "rig".to_string()).as_str() {
            "rig" => SpreadFamily::rig_levels(),
            level => SpreadFamily::scaled(level.parse::<Mismatch>().expect("a level").spec()),
        },
        scales: env("SCALES", "0.5,1,1.5,2,2.5".to_string())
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
    // Besides the rig's two levels, spreads off the family's line: harsh's shape at half its size
    // (margin rises near the model), and typical's at 1.5 times (none far from it).
    let sets = [
        ("typical", Mismatch::Typical, None),
        ("harsh", Mismatch::Harsh, None),
        (
            "0.5 × harsh",
            Mismatch::Harsh,
            Some(Mismatch::Harsh.spec().scaled(0.5)),
        ),
        (
            "1.5 × typical",
            Mismatch::Typical,
            Some(Mismatch::Typical.spec().scaled(1.5)),
        ),
    ];
    for (name, level, spread) in sets {
        let held_out: &[(u64, usize)] = if spread.is_some() {
            &[(40_000, 50), (10_000, 100)]
        } else {
            &[(40_000, 50), (10_000, 100), (20_000, 100), (30_000, 100)]
        };
        for &(seed, logs) in held_out {
            let mut trial = TrialConfig {
                logs,
                seed,
                ..TrialConfig::default()
            };
            trial.rig.mismatch = level;
            trial.rig.spread = spread;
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
                "| {name} | {seed}–{} | {} | {:.2} | ±{:.3} | {:.0} % | {:.0} % | {:.3} / {:.3} | {} / {} |",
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
