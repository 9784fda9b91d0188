//! Write one log of the second rig (`second_rig`) as CSV, and its truth as JSON beside it.
//! `cargo run --release -p pumpwatch-core --example second_rig_log -- OUT.csv [SEED] [Y] [LEVEL] [SWITCHES]`
//! (LEVEL none|typical|harsh; SWITCHES all, none, or a comma list of `Nuisances::NAMES`).
use pumpwatch_core::second_rig::{BenchConfig, BenchDialect, BenchLevel, Nuisances, run};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).expect("an output path");
    let seed = args.get(2).map_or(1, |s| s.parse().expect("a seed"));
    let y = args
        .get(3)
        .map_or(1.0, |s| s.parse().expect("a leakage factor"));
    let level = match args.get(4).map(String::as_str) {
        Some("none") => BenchLevel::None,
        Some("harsh") => BenchLevel::Harsh,
        _ => BenchLevel::Typical,
    };
    let nuisances = match args.get(5).map(String::as_str) {
        None | Some("all") => Nuisances::ALL,
        Some("none") => Nuisances::NONE,
        Some(list) => {
            let mut n = Nuisances::NONE;
            for name in list.split(',') {
                let one = Nuisances::only(name).unwrap_or_else(|| panic!("no switch `{name}`"));
                n = n.or(one);
            }
            n
        }
    };
    let log = run(&BenchConfig {
        r_slope_factor: y,
        seed,
        level,
        nuisances,
        ..BenchConfig::default()
    })
    .expect("a bench log");
    std::fs::write(out, log.to_csv(BenchDialect::MillisecondsKpa)).expect("written");
    std::fs::write(
        format!("{out}.truth.json"),
        serde_json::to_string_pretty(&log.truth).expect("json"),
    )
    .expect("written");
}
