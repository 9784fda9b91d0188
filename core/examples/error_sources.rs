//! Where the default estimator's error on mismatched rig logs comes from: the pump drawn at one
//! level and the instruments at another, then the `harsh` pump's deviations one group at a time
//! (`docs/assessment.md`, "Intervals").
//! `cargo run --release -p pumpwatch-core --example error_sources`
//!
//! Environment: `LOGS` (50 for the first table, twice that for the second), `SEED` (10000: the
//! choice logs, not the held-out seed-40000 ones).
use pumpwatch_core::dataset::{DatasetConfig, generate};
use pumpwatch_core::estimator::{Recipe, train};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{Mismatch, MismatchSpec};
use pumpwatch_core::trial::{self, TrialConfig};
use std::sync::atomic::AtomicBool;

mod common;
use common::env;

fn main() {
    let no = AtomicBool::new(false);
    let recipe = Recipe::recommended(&Signal::ALL);
    let ds = generate(
        &recipe.dataset(3000, DatasetConfig::default().seed),
        &|_| {},
        &no,
    )
    .expect("the default's training set");
    let est = train(&ds, &recipe.train_config(), &|_| {}, &no).expect("the default estimator");
    let logs: usize = env("LOGS", 50);
    let seed: u64 = env("SEED", 10_000);
    let score = |spread: MismatchSpec, logs: usize| {
        let mut config = TrialConfig {
            logs,
            seed,
            ..TrialConfig::default()
        };
        config.rig.spread = Some(spread);
        let r = trial::run(&est, &PumpParams::default(), &config, &|_, _| {}, &no);
        format!("{:.3} | {:+.3} | {}", r.rmse, r.bias, r.failures)
    };

    println!("{logs} rig logs from seed {seed} per row\n");
    println!("| pump | instruments | RMSE (–) | bias (–) | no estimate |\n|---|---|---|---|---|");
    for pump in [Mismatch::Harsh, Mismatch::Typical] {
        let mut others = vec![Mismatch::Harsh, Mismatch::Typical, Mismatch::None];
        others.retain(|&i| i != pump);
        for instruments in std::iter::once(pump).chain(others) {
            let spread = MismatchSpec::pump_and_instruments(pump, instruments);
            println!("| {pump:?} | {instruments:?} | {} |", score(spread, logs));
        }
    }

    let base = MismatchSpec::pump_and_instruments(Mismatch::Harsh, Mismatch::Typical);
    let none = Mismatch::None.spec();
    let only = |groups: &[&str]| {
        let keep = |g: &str| groups.contains(&g);
        MismatchSpec {
            bulk_modulus_half_width: if keep("bulk moduli") {
                base.bulk_modulus_half_width
            } else {
                0.0
            },
            parameter_sigma: if keep("lumped constants") {
                base.parameter_sigma
            } else {
                0.0
            },
            k_ls_half_width: if keep("K_ls") {
                base.k_ls_half_width
            } else {
                0.0
            },
            k_load_half_width: if keep("load orifices") {
                base.k_load_half_width
            } else {
                0.0
            },
            k_load_step_sigma: if keep("load orifices") {
                base.k_load_step_sigma
            } else {
                0.0
            },
            margin_shift: if keep("margin") {
                base.margin_shift
            } else {
                none.margin_shift
            },
            ..base
        }
    };
    let all = [
        "bulk moduli",
        "lumped constants",
        "K_ls",
        "load orifices",
        "margin",
    ];
    println!(
        "\n`harsh` pump, `typical` instruments, {} logs per row\n",
        2 * logs
    );
    println!("| drawn | RMSE (–) | bias (–) | no estimate |\n|---|---|---|---|");
    for group in all {
        println!("| {group} only | {} |", score(only(&[group]), 2 * logs));
    }
    let but_margin: Vec<&str> = all.iter().copied().filter(|g| *g != "margin").collect();
    println!(
        "| everything but the margin | {} |",
        score(only(&but_margin), 2 * logs)
    );
    println!("| everything | {} |", score(only(&all), 2 * logs));
}
