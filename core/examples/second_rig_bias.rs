//! Where the common positive bias on independently made logs comes from: the second rig
//! (`second_rig`) with one nuisance switched on at a time, at its `typical` sizes, scored with
//! the default estimator and the plateau baseline (`docs/assessment.md`, "The second rig").
//! `cargo run --release -p pumpwatch-core --example second_rig_bias`
//!
//! Environment: `LOGS` (50 per row), `SEED` (70000: bias-study logs, none of the table's),
//! `LEVEL` (typical), `ONLY` (a comma list of switch names to run, default all and "all"),
//! `ESTIMATOR` (a JSON artifact to load instead of training the default; it is written to
//! `target/second_rig_default.json` after training), `MARGIN` (`lo,hi`: the training set's
//! margin-after-the-step range instead of the recipe's), `RAMP` (`lo,hi`: valve ramps drawn
//! into the training set, s), `OWN` (1: also the own rig's
//! `typical` and `harsh` choice logs from seed 10000).
use pumpwatch_core::dataset::generate;
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{Estimator, StepEstimator};
use pumpwatch_core::estimator::{Recipe, train};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::Mismatch;
use pumpwatch_core::second_rig::{BenchLevel, Nuisances};
use pumpwatch_core::trial::{self, SecondRigTrial, TrialConfig};
use std::sync::atomic::AtomicBool;

mod common;
use common::{default_estimator, env};

fn main() {
    let no = AtomicBool::new(false);
    let logs: usize = env("LOGS", 50);
    let seed: u64 = env("SEED", 70_000);
    let level = match std::env::var("LEVEL").as_deref() {
        Ok("harsh") => BenchLevel::Harsh,
        Ok("none") => BenchLevel::None,
        _ => BenchLevel::Typical,
    };
    let (ds, est) = match std::env::var("ESTIMATOR") {
        Ok(path) => {
            let est = Estimator::from_json(&std::fs::read_to_string(&path).expect("readable"))
                .expect("an artifact");
            (None, est)
        }
        Err(_) => {
            let pair = |name: &str| {
                std::env::var(name).ok().map(|m| {
                    let v: Vec<f64> = m.split(',').map(|x| x.parse().expect("a number")).collect();
                    (v[0], v[1])
                })
            };
            let (ds, est) = match (pair("MARGIN"), pair("RAMP")) {
                (None, None) => default_estimator(),
                (margin, ramp) => estimator_with(margin, ramp),
            };
            let _ = std::fs::write("target/second_rig_default.json", est.to_json());
            (Some(ds), est)
        }
    };
    let branchless = ds.as_ref().map(|ds| {
        let recipe = Recipe::recommended(&Signal::ALL);
        train(&ds.split_nominal().0, &recipe.train_config(), &|_| {}, &no)
            .expect("the estimator without its branch")
    });
    let plateau = ds.map(|ds| {
        PlateauEstimator::calibrated(&PumpParams::default(), &ds.split_nominal().0, 0.9)
            .expect("a plateau baseline")
    });
    let only: Vec<String> = std::env::var("ONLY")
        .map(|v| v.split(',').map(str::to_owned).collect())
        .unwrap_or_else(|_| {
            std::iter::once("none".to_owned())
                .chain(Nuisances::NAMES.iter().map(|s| (*s).to_owned()))
                .chain(std::iter::once("all".to_owned()))
                .collect()
        });
    let score = |e: &(dyn StepEstimator + Sync), nuisances: Nuisances| {
        let config = SecondRigTrial {
            logs,
            seed,
            level,
            nuisances,
            ..SecondRigTrial::default()
        };
        let r = trial::run_second_rig(
            e,
            &PumpParams::default(),
            &config,
            &|_| None,
            &|_, _| {},
            &no,
        );
        format!("{:.3} | {:+.3} | {}", r.rmse, r.bias, r.failures)
    };
    if std::env::var("OWN").is_ok_and(|v| v == "1") {
        for level in [Mismatch::Typical, Mismatch::Harsh] {
            let mut config = TrialConfig {
                logs,
                seed: 10_000,
                ..TrialConfig::default()
            };
            config.rig.mismatch = level;
            let r = trial::run(&est, &PumpParams::default(), &config, &|_, _| {}, &no);
            println!(
                "own rig {level:?}, {logs} logs from seed 10000: RMSE {:.3}, bias {:+.3}, no estimate {}",
                r.rmse, r.bias, r.failures
            );
        }
    }
    println!(
        "{logs} second-rig logs per row, seeds {seed}–{}, {level:?} sizes\n",
        seed + logs as u64 - 1
    );
    println!(
        "| switched on (with ripple) | default RMSE | bias | no estimate | without its nominal branch: RMSE | bias | no estimate | plateau RMSE | bias | no estimate |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for name in &only {
        // Ripple is the base of every row: a pump always has it, and without it the spectrum
        // has no piston line (the cutoff falls back on the steps' own spectrum).
        let ripple = Nuisances::only("ripple").expect("a switch");
        let nuisances = match name.as_str() {
            "all" => Nuisances::ALL,
            "none" => Nuisances::NONE,
            n => ripple.or(Nuisances::only(n).unwrap_or_else(|| panic!("no switch `{n}`"))),
        };
        let p = plateau
            .as_ref()
            .map_or("– | – | –".to_owned(), |p| score(p, nuisances));
        let b = branchless
            .as_ref()
            .map_or("– | – | –".to_owned(), |e| score(e, nuisances));
        println!("| {name} | {} | {b} | {p} |", score(&est, nuisances));
    }
}

/// The recipe's estimator with the training set's margin range replaced and valve ramps drawn.
fn estimator_with(
    margin: Option<(f64, f64)>,
    ramp: Option<(f64, f64)>,
) -> (pumpwatch_core::dataset::Dataset, Estimator) {
    let no = AtomicBool::new(false);
    let recipe = Recipe::recommended(&Signal::ALL);
    let mut setup = recipe.dataset(3000, pumpwatch_core::dataset::DatasetConfig::default().seed);
    if let Some(n) = setup.nuisance.as_mut() {
        if let Some(m) = margin {
            n.margin_shift = m;
        }
        if let Some(r) = ramp {
            n.valve_ramp_s = r;
        }
    }
    let ds = generate(&setup, &|_| {}, &no).expect("the training set");
    let est = train(&ds, &recipe.train_config(), &|_| {}, &no).expect("the estimator");
    (ds, est)
}
