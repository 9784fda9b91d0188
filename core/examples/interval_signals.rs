//! What in a test might say how far its pump is from its type, so that its interval could follow:
//! two candidate signals scored on labelled rig logs at `typical` and `harsh`
//! (`docs/assessment.md`, "Intervals"). Neither was adopted; this is how they were measured.
//! `cargo run --release -p pumpwatch-core --example interval_signals` (about 5 min on 2 cores)
//!
//! - the disagreement of the default with the plateau baseline and with the thesis's estimator
//!   (its nominal branch), and the interval q · |default − plateau|;
//! - the model fit's prior distance Σ((θ − μ)/σ)² of its fitted nuisance parameters (the bulk
//!   moduli left out; the first two steps of a test), and widths binned on it, calibrated on the
//!   logs of one seed and scored on another's.
//!
//! Environment: `LOGS` (100 per level and seed), `SEEDS` (10000,20000,30000; the first two are
//! the pair the binned widths are calibrated and scored on, both ways), `INSTRUMENTS` (a level:
//! every log's instruments at that level whatever its pump's, `RigConfig::spread`).
use pumpwatch_core::assessment::{AnalysisConfig, ServiceLimit, analyse, assess};
use pumpwatch_core::dataset::DatasetConfig;
use pumpwatch_core::estimator::model_fit::{ModelFitConfig, ModelFitEstimator};
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{Recipe, StepEstimator};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::log::{ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, MismatchSpec, PressureUnit};
use pumpwatch_core::trial::{TrialConfig, rig_config};
use rayon::prelude::*;

mod common;
use common::{default_estimator, env};

/// One scored test.
struct Row {
    truth: f64,
    default: f64,
    plateau: f64,
    thesis: f64,
    fit_distance: f64,
}

fn quantile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    // The conformal rank: the ⌈p·n⌉-th smallest.
    v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
}

fn median(v: Vec<f64>) -> f64 {
    quantile(v, 0.5)
}

fn main() {
    let (ds, est) = default_estimator();
    let recipe = Recipe::recommended(&Signal::ALL);
    let params = PumpParams::default();
    let plateau =
        PlateauEstimator::calibrated(&params, &ds.split_nominal().0, 0.9).expect("the baseline");
    let thesis = est
        .nominal
        .as_ref()
        .expect("the default has a branch")
        .estimator
        .clone();
    let setup = recipe.dataset(3000, DatasetConfig::default().seed);
    let fit = ModelFitEstimator::new(est.clone(), setup, ModelFitConfig::default()).unwrap();
    let logs: usize = env("LOGS", 100);
    let seeds: Vec<u64> = env("SEEDS", "10000,20000,30000".to_string())
        .split(',')
        .map(|s| s.parse().expect("a seed"))
        .collect();

    let instruments: Option<Mismatch> = std::env::var("INSTRUMENTS")
        .ok()
        .map(|s| s.parse().expect("none, typical or harsh"));
    let score = |level: Mismatch, seed: u64| -> Vec<Row> {
        let mut config = TrialConfig {
            logs,
            seed,
            ..TrialConfig::default()
        };
        config.rig.mismatch = level;
        if let Some(instruments) = &instruments {
            config.rig.spread = Some(MismatchSpec::pump_and_instruments(level, *instruments));
        }
        (0..logs)
            .into_par_iter()
            .filter_map(|i| {
                let rc = rig_config(&config, i);
                let csv = rig::run(&rc)
                    .ok()?
                    .to_csv(DaqDialect::Comma, PressureUnit::Psi);
                let read = read_log("rig.csv", csv.as_bytes(), &ReadOptions::default()).ok()?;
                let an = analyse(&read, &params, &est.grid(), &AnalysisConfig::default()).ok()?;
                let limit = ServiceLimit::default();
                let value = |e: &dyn StepEstimator| {
                    assess(e, &an, &params, &limit)
                        .map(|a| a.leakage_factor)
                        .ok()
                };
                let mut distances = Vec::new();
                for w in an.windows.iter().take(2) {
                    let Ok(f) = fit.fit(&w.sample) else { continue };
                    let d = fit.config.prior_distance(&f.values);
                    distances.push(d);
                }
                Some(Row {
                    truth: rc.r_slope_factor,
                    default: value(&est)?,
                    plateau: value(&plateau)?,
                    thesis: value(&thesis)?,
                    fit_distance: distances.iter().sum::<f64>() / distances.len().max(1) as f64,
                })
            })
            .collect()
    };
    let levels = [Mismatch::Typical, Mismatch::Harsh];
    // rows[level][seed]
    let rows: Vec<Vec<Vec<Row>>> = levels
        .iter()
        .map(|&l| seeds.iter().map(|&s| score(l, s)).collect())
        .collect();
    let err = |r: &Row| (r.default - r.truth).abs();

    println!(
        "{logs} rig logs per level and seed, seeds {seeds:?}, instruments {}\n",
        instruments.map_or("at the pump's level".to_string(), |i| format!("{i:?}"))
    );
    println!(
        "| mismatch | tests | default's error, 90th percentile (–) | median \\|default − thesis's\\| (–) | median \\|default − plateau\\| (–) | fit distance: median, 10th, 90th percentile |"
    );
    println!("|---|---|---|---|---|---|");
    for (l, level) in levels.iter().enumerate() {
        let all: Vec<&Row> = rows[l].iter().flatten().collect();
        let d: Vec<f64> = all.iter().map(|r| r.fit_distance).collect();
        println!(
            "| {level:?} | {} | {:.3} | {:.3} | {:.3} | {:.1}, {:.1}, {:.1} |",
            all.len(),
            quantile(all.iter().map(|r| err(r)).collect(), 0.9),
            median(all.iter().map(|r| (r.default - r.thesis).abs()).collect()),
            median(all.iter().map(|r| (r.default - r.plateau).abs()).collect()),
            median(d.clone()),
            quantile(d.clone(), 0.1),
            quantile(d, 0.9),
        );
    }

    println!("\nq · |default − plateau| as the half-width: coverage per seed, median half-width\n");
    println!("| q | typical | harsh | median half-width typical / harsh (–) |\n|---|---|---|---|");
    for q in [3.0, 4.0, 5.0] {
        let cell = |l: usize| {
            rows[l]
                .iter()
                .map(|set| {
                    let hit = set
                        .iter()
                        .filter(|r| err(r) <= q * (r.default - r.plateau).abs())
                        .count();
                    format!("{:.0} %", 100.0 * hit as f64 / set.len() as f64)
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let width = |l: usize| {
            median(
                rows[l]
                    .iter()
                    .flatten()
                    .map(|r| q * (r.default - r.plateau).abs())
                    .collect(),
            )
        };
        println!(
            "| {q} | {} | {} | {:.3} / {:.3} |",
            cell(0),
            cell(1),
            width(0),
            width(1)
        );
    }

    if seeds.len() >= 2 {
        println!(
            "\nWidths binned on the fit distance (equal-count bins of the calibration logs, both levels), calibrated on one seed's logs and scored on the other's\n"
        );
        println!(
            "| calibrated on | scored on | bins | widths (–) | coverage typical | coverage harsh |\n|---|---|---|---|---|---|"
        );
        for (cal, test) in [(0, 1), (1, 0)] {
            let calibration: Vec<&Row> = (0..2).flat_map(|l| rows[l][cal].iter()).collect();
            for bins in [2, 3, 4] {
                let edges: Vec<f64> = (1..bins)
                    .map(|k| {
                        quantile(
                            calibration.iter().map(|r| r.fit_distance).collect(),
                            k as f64 / bins as f64,
                        )
                    })
                    .collect();
                let bin = |d: f64| edges.iter().filter(|&&e| d > e).count();
                let widths: Vec<f64> = (0..bins)
                    .map(|b| {
                        quantile(
                            calibration
                                .iter()
                                .filter(|r| bin(r.fit_distance) == b)
                                .map(|r| err(r))
                                .collect(),
                            0.9,
                        )
                    })
                    .collect();
                let coverage = |l: usize| {
                    let set = &rows[l][test];
                    let hit = set
                        .iter()
                        .filter(|r| err(r) <= widths[bin(r.fit_distance)])
                        .count();
                    100.0 * hit as f64 / set.len() as f64
                };
                println!(
                    "| {} | {} | {bins} | {} | {:.0} % | {:.0} % |",
                    seeds[cal],
                    seeds[test],
                    widths
                        .iter()
                        .map(|w| format!("{w:.3}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    coverage(0),
                    coverage(1)
                );
            }
        }
    }
}
