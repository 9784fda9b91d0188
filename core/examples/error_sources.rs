//! Where the default estimator's error on mismatched rig logs comes from: the pump drawn at one
//! level and the instruments at another, then the `harsh` pump's deviations one group at a time
//! (`docs/assessment.md`, "Intervals").
//! `cargo run --release -p pumpwatch-core --example error_sources`
//!
//! Environment: `LOGS` (50 for the first table, twice that for the second), `SEED` (10000: the
//! choice logs, not the held-out seed-40000 ones).
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{Mismatch, MismatchSpec};
use pumpwatch_core::trial::{self, TrialConfig};
use std::sync::atomic::AtomicBool;

mod common;
use common::{default_estimator, env};

fn main() {
    let no = AtomicBool::new(false);
    let (_, est) = default_estimator();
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
    let only = |groups: &[&str]| {
        // A group's deviation as `harsh` draws it, or none.
        let of = |group: &str, v: f64| if groups.contains(&group) { v } else { 0.0 };
        MismatchSpec {
            bulk_modulus_half_width: of("bulk moduli", base.bulk_modulus_half_width),
            parameter_sigma: of("lumped constants", base.parameter_sigma),
            k_ls_half_width: of("K_ls", base.k_ls_half_width),
            k_load_half_width: of("load orifices", base.k_load_half_width),
            k_load_step_sigma: of("load orifices", base.k_load_step_sigma),
            margin_shift: (
                of("margin", base.margin_shift.0),
                of("margin", base.margin_shift.1),
            ),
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
