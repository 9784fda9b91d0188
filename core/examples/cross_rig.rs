//! Choosing by the worst case over both rigs (issue 27): the default recipe's estimator with the
//! training set's margin-after-the-step range as given, the plateau baseline fitted on the same
//! set, and blends of the two, scored on the own rig's choice logs (seed 10000) and the second
//! rig's study logs (seed 70000) at `typical` and `harsh` — none of them the table's held-out
//! logs. `cargo run --release -p pumpwatch-core --example cross_rig`
//!
//! Environment: `LOGS` (50 per level and rig), `MARGIN` (`lo,hi`, default the recipe's),
//! `PLATEAU_MARGIN` (`lo,hi`: fit the plateau's line on a set with this margin range instead),
//! `WEIGHTS` (e.g. `0,0.25,0.5`: also the recipe's estimator with the blend trained in at each
//! weight, its interval read at the fleet after a spread calibration, about a minute each).
use pumpwatch_core::dataset::{Dataset, generate};
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{Recipe, StepEstimator, train};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::Mismatch;
use pumpwatch_core::second_rig::{BenchLevel, Nuisances};
use pumpwatch_core::trial::{self, SecondRigTrial, TrialConfig, TrialReport};
use std::sync::atomic::AtomicBool;

mod common;
use common::env;

fn pair(name: &str) -> Option<(f64, f64)> {
    std::env::var(name).ok().map(|m| {
        let v: Vec<f64> = m.split(',').map(|x| x.parse().expect("a number")).collect();
        (v[0], v[1])
    })
}

fn dataset(margin: Option<(f64, f64)>) -> Dataset {
    let no = AtomicBool::new(false);
    let recipe = Recipe::recommended(&Signal::ALL);
    let mut setup = recipe.dataset(
        Recipe::SAMPLES,
        pumpwatch_core::dataset::DatasetConfig::default().seed,
    );
    if let (Some(n), Some(m)) = (setup.nuisance.as_mut(), margin) {
        n.margin_shift = m;
    }
    generate(&setup, &|_| {}, &no).expect("the training set")
}

fn main() {
    let no = AtomicBool::new(false);
    let logs: usize = env("LOGS", 50);
    let margin = pair("MARGIN");
    let ds = dataset(margin);
    let recipe = Recipe::recommended(&Signal::ALL);
    // The windows' estimator alone: the blends below are made here, the recipe's own one
    // (`RECIPE=1`) is scored beside them as a check that it is the same.
    let windows_only = pumpwatch_core::estimator::TrainConfig {
        plateau_weight: None,
        ..recipe.train_config()
    };
    let est = train(&ds, &windows_only, &|_| {}, &no).expect("the estimator");
    let plateau_set = match pair("PLATEAU_MARGIN") {
        Some(m) => dataset(Some(m)),
        None => ds,
    };
    let plateau =
        PlateauEstimator::calibrated(&PumpParams::default(), &plateau_set.split_nominal().0, 0.9)
            .expect("a plateau baseline");
    let params = PumpParams::default();
    let score = |e: &(dyn StepEstimator + Sync), rig: usize| cell(e, rig, logs, &|_| None);
    let names = ["own typical", "own harsh", "second typical", "second harsh"];
    println!(
        "margin {:?}, plateau margin {:?}, {logs} logs per column\n",
        margin,
        pair("PLATEAU_MARGIN")
    );
    println!("| weight of the PCA | {} | worst |", names.join(" | "));
    println!("|---|---|---|---|---|---|");
    let reports: Vec<(TrialReport, TrialReport)> = (0..4)
        .map(|rig| (score(&est, rig), score(&plateau, rig)))
        .collect();
    for w in [1.0, 0.75, 0.5, 0.25, 0.0] {
        let mut cells = Vec::new();
        let mut worst: f64 = 0.0;
        for (pca, plat) in &reports {
            let errors: Vec<f64> = pca
                .logs
                .iter()
                .zip(&plat.logs)
                .filter_map(|(a, b)| match (a.estimate, b.estimate) {
                    (Some(x), Some(y)) => Some(w * x + (1.0 - w) * y - a.truth),
                    _ => None,
                })
                .collect();
            let n = errors.len() as f64;
            let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
            let bias = errors.iter().sum::<f64>() / n;
            worst = worst.max(rmse);
            cells.push(format!("{rmse:.3} ({bias:+.3})"));
        }
        println!("| {w:.2} | {} | {worst:.3} |", cells.join(" | "));
    }
    // The estimator trained with the blend inside, per weight, its interval read at the fleet
    // (a spread calibration as `reproduce robustness` makes one, about a minute each).
    let weights: Vec<f64> = std::env::var("WEIGHTS")
        .map(|v| v.split(',').map(|x| x.parse().expect("a weight")).collect())
        .unwrap_or_default();
    for weight in weights {
        let config = pumpwatch_core::estimator::TrainConfig {
            plateau_weight: (weight > 0.0).then_some(weight),
            ..recipe.train_config()
        };
        let blended = train(&ds_again(margin), &config, &|_| {}, &no).expect("the estimator");
        let calibration = trial::calibrate_spread(
            &blended,
            &params,
            &pumpwatch_core::dataset::DatasetConfig::default(),
            &trial::SpreadConfig::default(),
            &|_, _| {},
            &no,
        )
        .expect("a spread calibration");
        let fit = calibration.fit_for(&blended).expect("the distance's fit");
        let measure = |a: &pumpwatch_core::assessment::LogAnalysis| {
            calibration.test_distance(&fit, &a.windows)
        };
        let cells: Vec<String> = (0..4)
            .map(|rig| {
                let r = cell(&blended, rig, logs, &measure);
                let (interval, coverage) = r.fleet_coverage(&calibration).expect("a fleet");
                format!(
                    "{:.3} ({:+.3}), {:.0} % at ±{:.3}",
                    r.rmse,
                    r.bias,
                    100.0 * coverage,
                    interval.half_width
                )
            })
            .collect();
        println!(
            "| plateau weight {weight} trained in, fleet-read 90 % interval | {} | |",
            cells.join(" | ")
        );
    }
}

/// Column `rig` of the table (own `typical`, own `harsh`, second `typical`, second `harsh`):
/// `estimator` scored on its `logs` choice logs, `measure` kept as each log's distance.
fn cell(
    estimator: &(dyn StepEstimator + Sync),
    rig: usize,
    logs: usize,
    measure: &(dyn Fn(&pumpwatch_core::assessment::LogAnalysis) -> Option<f64> + Sync),
) -> TrialReport {
    let (params, no) = (PumpParams::default(), AtomicBool::new(false));
    if rig < 2 {
        let mut config = TrialConfig {
            logs,
            seed: 10_000,
            ..TrialConfig::default()
        };
        config.rig.mismatch = [Mismatch::Typical, Mismatch::Harsh][rig];
        trial::run_measuring(estimator, &params, &config, measure, &|_, _| {}, &no)
    } else {
        let config = SecondRigTrial {
            logs,
            seed: 70_000,
            level: [BenchLevel::Typical, BenchLevel::Harsh][rig - 2],
            nuisances: Nuisances::ALL,
            ..SecondRigTrial::default()
        };
        trial::run_second_rig(estimator, &params, &config, measure, &|_, _| {}, &no)
    }
}

fn ds_again(margin: Option<(f64, f64)>) -> Dataset {
    dataset(margin)
}
