//! Where the common positive bias on independently made logs comes from: the second rig
//! (`second_rig`) with one nuisance switched on at a time, at its `typical` sizes, scored with
//! the default estimator and the plateau baseline (`docs/assessment.md`, "The second rig").
//! `cargo run --release -p pumpwatch-core --example second_rig_bias`
//!
//! Environment: `LOGS` (50 per row), `SEED` (70000: bias-study logs, none of the table's),
//! `LEVEL` (typical), `ONLY` (a comma list of switch names to run, default all and "all"),
//! `ESTIMATOR` (a JSON artifact to load instead of training the default; it is written to
//! `target/second_rig_default.json` after training).
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{Estimator, StepEstimator};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::second_rig::{BenchLevel, Nuisances};
use pumpwatch_core::trial::{self, SecondRigTrial};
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
            let (ds, est) = default_estimator();
            let _ = std::fs::write("target/second_rig_default.json", est.to_json());
            (Some(ds), est)
        }
    };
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
    println!(
        "{logs} second-rig logs per row, seeds {seed}–{}, {level:?} sizes\n",
        seed + logs as u64 - 1
    );
    println!(
        "| switched on | default RMSE | default bias | no estimate | plateau RMSE | plateau bias | no estimate |\n|---|---|---|---|---|---|---|"
    );
    for name in &only {
        let nuisances = match name.as_str() {
            "all" => Nuisances::ALL,
            "none" => Nuisances::NONE,
            n => Nuisances::only(n).unwrap_or_else(|| panic!("no switch `{n}`")),
        };
        let p = plateau
            .as_ref()
            .map_or("– | – | –".to_owned(), |p| score(p, nuisances));
        println!("| {name} | {} | {p} |", score(&est, nuisances));
    }
}
