//! Which default generalises: the default's recipe with the training set's margin-after-the-step
//! prior replaced, its plateau baseline fitted on the same set, and blends of the two, scored on
//! the choice logs of both rigs (own rig seeds 10000–10049, second rig 70000–70049, `typical`
//! and `harsh`; never the held-out 40000 / 60000 sets) — `docs/assessment.md`, "Which default,
//! and why". Every log is read and analysed once; each estimator then assesses the analyses.
//! `cargo run --release -p pumpwatch-core --example default_choice`
//!
//! Environment: `LOGS` (50 per level and rig), `OWN_SEED` (10000), `SECOND_SEED` (70000),
//! `MARGINS` (`lo,hi;lo,hi;…`: the priors to try, default `-0.08,0.02;-0.06,0.02;-0.06,0.03;
//! -0.05,0.03;-0.04,0.03`), `WEIGHTS` (`w,w,…`: the plateau's share of the blend, default
//! `0,0.25,0.5,0.75,1`), `SAMPLES` (3000 with the nuisance, and as many of the nominal pump).
//! `HELD_OUT=1`: instead, the default of `Recipe::recommended` as the service trains it (the
//! blend inside the estimator, per step), the same without its blend (the default before
//! issue 27), and the plateau baseline on the `typical` set, on the held-out logs (own rig
//! 40000–40049, second rig 60000–60049) unless the seeds are given; with `FLEET=1` also the
//! default's interval read at the fleet (a spread calibration with `SpreadConfig`'s defaults,
//! each cell's logs as one type's fleet), as `reproduce robustness`'s last rows.
use pumpwatch_core::assessment::{AnalysisConfig, LogAnalysis, ServiceLimit, analyse, assess};
use pumpwatch_core::dataset::{DatasetConfig, generate};
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{Recipe, StepEstimator, train};
use pumpwatch_core::grid::{Grid, Signal};
use pumpwatch_core::log::{ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit};
use pumpwatch_core::second_rig::{self, BenchDialect, BenchLevel};
use pumpwatch_core::trial::{self, SecondRigTrial, TrialConfig};
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

mod common;
use common::env;

/// One set of labelled logs, analysed: (true factor, the analysis or why none).
struct Cell {
    name: String,
    logs: Vec<(f64, Option<LogAnalysis>)>,
}

fn own(level: Mismatch, logs: usize, seed: u64, grid: &Grid, params: &PumpParams) -> Cell {
    let mut config = TrialConfig {
        logs,
        seed,
        ..TrialConfig::default()
    };
    config.rig.mismatch = level;
    let formats = [
        (DaqDialect::Comma, PressureUnit::Psi),
        (DaqDialect::SemicolonDecimalComma, PressureUnit::Bar),
        (DaqDialect::Tab, PressureUnit::Mpa),
    ];
    let logs = (0..logs)
        .into_par_iter()
        .map(|i| {
            let rc = trial::rig_config(&config, i);
            let (dialect, unit) = formats[i % formats.len()];
            let analysis = rig::run(&rc).ok().and_then(|log| {
                let csv = log.to_csv(dialect, unit);
                let read = read_log("rig.csv", csv.as_bytes(), &ReadOptions::default()).ok()?;
                analyse(&read, params, grid, &AnalysisConfig::default()).ok()
            });
            (rc.r_slope_factor, analysis)
        })
        .collect();
    Cell {
        name: format!("own {level:?}"),
        logs,
    }
}

fn second(level: BenchLevel, logs: usize, seed: u64, grid: &Grid, params: &PumpParams) -> Cell {
    let config = SecondRigTrial {
        logs,
        seed,
        level,
        ..SecondRigTrial::default()
    };
    let logs = (0..logs)
        .into_par_iter()
        .map(|i| {
            let bc = config.bench_config(i);
            let analysis = second_rig::run(&bc).ok().and_then(|log| {
                let csv = log.to_csv(BenchDialect::ALL[i % BenchDialect::ALL.len()]);
                let read = read_log("bench.csv", csv.as_bytes(), &ReadOptions::default()).ok()?;
                analyse(&read, params, grid, &AnalysisConfig::default()).ok()
            });
            (bc.r_slope_factor, analysis)
        })
        .collect();
    Cell {
        name: format!("second {level:?}"),
        logs,
    }
}

/// Each log's estimate (None where it gave none).
type Estimates = Vec<Option<f64>>;

/// Each log's estimate by `e`.
fn estimates(e: &(dyn StepEstimator + Sync), cell: &Cell, params: &PumpParams) -> Estimates {
    cell.logs
        .par_iter()
        .map(|(_, a)| {
            let a = a.as_ref()?;
            assess(e, a, params, &ServiceLimit::default())
                .ok()
                .map(|r| r.leakage_factor)
        })
        .collect()
}

/// RMSE and bias of the blend `(1 − w)·a + w·b` over the logs where both gave one.
fn score(cell: &Cell, a: &[Option<f64>], b: &[Option<f64>], w: f64) -> (f64, f64, usize) {
    let errors: Vec<f64> = cell
        .logs
        .iter()
        .zip(a.iter().zip(b))
        .filter_map(|((truth, _), (a, b))| Some((1.0 - w) * (*a)? + w * (*b)? - truth))
        .collect();
    let n = errors.len().max(1) as f64;
    let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    (
        rmse,
        errors.iter().sum::<f64>() / n,
        cell.logs.len() - errors.len(),
    )
}

fn main() {
    let no = AtomicBool::new(false);
    let params = PumpParams::default();
    let grid = Grid::default();
    let logs: usize = env("LOGS", 50);
    let own_seed: u64 = env("OWN_SEED", 10_000);
    let second_seed: u64 = env("SECOND_SEED", 70_000);
    let samples: usize = env("SAMPLES", 3000);
    let margins: Vec<(f64, f64)> = std::env::var("MARGINS")
        .unwrap_or_else(|_| "-0.08,0.02;-0.06,0.02;-0.06,0.03;-0.05,0.03;-0.04,0.03".into())
        .split(';')
        .map(|p| {
            let v: Vec<f64> = p
                .split(',')
                .map(|x| x.trim().parse().expect("a number"))
                .collect();
            (v[0], v[1])
        })
        .collect();
    let weights: Vec<f64> = std::env::var("WEIGHTS")
        .unwrap_or_else(|_| "0,0.25,0.5,0.75,1".into())
        .split(',')
        .map(|x| x.trim().parse().expect("a number"))
        .collect();
    let held_out = std::env::var("HELD_OUT").is_ok_and(|v| v == "1");
    let (own_seed, second_seed) = if held_out {
        (env("OWN_SEED", 40_000), env("SECOND_SEED", 60_000))
    } else {
        (own_seed, second_seed)
    };
    let t = Instant::now();
    let cells = [
        own(Mismatch::Typical, logs, own_seed, &grid, &params),
        own(Mismatch::Harsh, logs, own_seed, &grid, &params),
        second(BenchLevel::Typical, logs, second_seed, &grid, &params),
        second(BenchLevel::Harsh, logs, second_seed, &grid, &params),
    ];
    eprintln!("logs analysed in {:.0} s", t.elapsed().as_secs_f64());
    println!(
        "{logs} logs per cell: own rig seeds {own_seed}–{}, second rig {second_seed}–{}; RMSE (bias), no estimate in []\n",
        own_seed + logs as u64 - 1,
        second_seed + logs as u64 - 1
    );
    let header: Vec<&str> = cells.iter().map(|c| c.name.as_str()).collect();
    println!(
        "| margin prior | plateau share | {} | worst |\n|---|---|{}---|",
        header.join(" | "),
        "---|".repeat(cells.len())
    );
    let recipe = Recipe::recommended(&Signal::ALL);
    if held_out {
        let t = Instant::now();
        let setup = recipe.dataset(samples, DatasetConfig::default().seed);
        let ds = generate(&setup, &|_| {}, &no).expect("the training set");
        let t_ds = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let new = train(&ds, &recipe.train_config(), &|_| {}, &no).expect("the default");
        let t_train = t.elapsed().as_secs_f64();
        let old_config = pumpwatch_core::estimator::TrainConfig {
            plateau_share: None,
            ..recipe.train_config()
        };
        let old = train(&ds, &old_config, &|_| {}, &no).expect("the default before");
        let typical = generate(
            &DatasetConfig {
                samples,
                nuisance: Some(pumpwatch_core::dataset::NuisanceRanges::of(
                    Mismatch::Typical,
                )),
                ..DatasetConfig::default()
            },
            &|_| {},
            &no,
        )
        .expect("the typical set");
        let plateau = PlateauEstimator::calibrated(&params, &typical, 0.9).expect("a baseline");
        eprintln!("training set {t_ds:.0} s, the default trained in {t_train:.1} s");
        println!(
            "| estimator | {} |\n|---|{}",
            header.join(" | "),
            "---|".repeat(cells.len())
        );
        for (name, e) in [
            (
                format!("default (blend, share {:?})", recipe.plateau_share),
                &new as &(dyn StepEstimator + Sync),
            ),
            ("default before (no blend)".to_owned(), &old),
            ("plateau baseline, typical set".to_owned(), &plateau),
        ] {
            let text: Vec<String> = cells
                .iter()
                .map(|c| {
                    let a = estimates(e, c, &params);
                    let (r, bias, f) = score(c, &a, &a, 0.0);
                    let f = if f > 0 {
                        format!(" [{f}]")
                    } else {
                        String::new()
                    };
                    format!("{r:.3} ({bias:+.3}){f}")
                })
                .collect();
            println!("| {name} | {} |", text.join(" | "));
        }
        if std::env::var("FLEET").is_ok_and(|v| v == "1") {
            fleet(&new, &cells, &params);
        }
        return;
    }
    for margin in margins {
        let t = Instant::now();
        let mut setup = recipe.dataset(samples, DatasetConfig::default().seed);
        if let Some(n) = setup.nuisance.as_mut() {
            n.margin_shift = margin;
        }
        let ds = generate(&setup, &|_| {}, &no).expect("the training set");
        let pca = train(&ds, &recipe.train_config(), &|_| {}, &no).expect("the estimator");
        let plateau = PlateauEstimator::calibrated(&params, &ds.split_nominal().0, 0.9)
            .expect("a plateau baseline");
        eprintln!(
            "trained on {margin:?} in {:.0} s",
            t.elapsed().as_secs_f64()
        );
        let per: Vec<(Estimates, Estimates)> = cells
            .iter()
            .map(|c| (estimates(&pca, c, &params), estimates(&plateau, c, &params)))
            .collect();
        for &w in &weights {
            let scores: Vec<(f64, f64, usize)> = cells
                .iter()
                .zip(&per)
                .map(|(c, (a, b))| score(c, a, b, w))
                .collect();
            let worst = scores.iter().map(|s| s.0).fold(0.0, f64::max);
            let text: Vec<String> = scores
                .iter()
                .map(|(r, b, f)| {
                    let f = if *f > 0 {
                        format!(" [{f}]")
                    } else {
                        String::new()
                    };
                    format!("{r:.3} ({b:+.3}){f}")
                })
                .collect();
            println!(
                "| {:+.0}…{:+.0} % | {w:.2} | {} | {worst:.3} |",
                margin.0 * 100.0,
                margin.1 * 100.0,
                text.join(" | ")
            );
        }
    }
}

/// The default's interval read at the fleet: each cell's logs as one type's fleet.
fn fleet(est: &pumpwatch_core::estimator::Estimator, cells: &[Cell], params: &PumpParams) {
    use pumpwatch_core::trial::{SpreadConfig, TrialLog, TrialReport};
    let t = Instant::now();
    let calibration = trial::calibrate_spread(
        est,
        params,
        &DatasetConfig::default(),
        &SpreadConfig::default(),
        &|_, _| {},
        &AtomicBool::new(false),
    )
    .expect("a spread calibration");
    let fit = calibration.fit_for(est).expect("the distance's fit");
    eprintln!("spread calibration in {:.0} s", t.elapsed().as_secs_f64());
    println!(
        "\n| fleet-read interval | median distance | half-width | coverage |\n|---|---|---|---|"
    );
    for cell in cells {
        let logs: Vec<TrialLog> = cell
            .logs
            .par_iter()
            .map(|(truth, a)| {
                let r = a
                    .as_ref()
                    .and_then(|a| assess(est, a, params, &ServiceLimit::default()).ok());
                TrialLog {
                    seed: 0,
                    truth: *truth,
                    estimate: r.as_ref().map(|r| r.leakage_factor),
                    interval: r.as_ref().map(|r| (r.lower, r.upper)),
                    steps_used: r.as_ref().map_or(0, |r| r.steps.len()),
                    steps_found: r.as_ref().map_or(0, |r| r.steps_found),
                    error: None,
                    distance: a
                        .as_ref()
                        .and_then(|a| calibration.test_distance(&fit, &a.windows)),
                }
            })
            .collect();
        let report = TrialReport {
            logs,
            rmse: 0.0,
            bias: 0.0,
            coverage: 0.0,
            failures: 0,
        };
        match (report.fleet(), report.fleet_coverage(&calibration)) {
            (Some(f), Some((interval, coverage))) => println!(
                "| {} | {:.2} | ±{:.3} | {:.0} % |",
                cell.name,
                f.median_distance,
                interval.half_width,
                100.0 * coverage
            ),
            _ => println!("| {} | – | – | no fleet |", cell.name),
        }
    }
}
