//! The model-based estimate (issue 13) scored on labelled rig logs beside the PCA estimate it
//! starts from. `cargo run --release -p pumpwatch-core --example model_fit_trial`
//!
//! Environment (for choosing settings on other seeds): `LOGS` (50), `SEED` (40000), `LEVELS`
//! (`none,typical,harsh`), `FIT` (the parameter set, see `fit_config`), `TIMING` (1: time one
//! 10-step 10 kHz log's assessment).
use pumpwatch_core::assessment::{AnalysisConfig, ServiceLimit, analyse, assess};
use pumpwatch_core::dataset::{DatasetConfig, NuisanceRanges, generate};
use pumpwatch_core::estimator::model_fit::{
    FitParameter, ModelFitConfig, ModelFitEstimator, Parameter,
};
use pumpwatch_core::estimator::{NoiseConfig, PerSignal, StepEstimator, TrainConfig, train};
use pumpwatch_core::log::{ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit};
use pumpwatch_core::trial::{self, TrialConfig, TrialReport};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

mod common;
use common::env;

fn fit_config(name: &str) -> ModelFitConfig {
    if name == "default" {
        let mut c = ModelFitConfig::default();
        if let Some(m) = c
            .parameters
            .iter_mut()
            .find(|p| p.parameter == Parameter::MarginAfter)
        {
            *m = FitParameter::nuisance(
                Parameter::MarginAfter,
                env("MARGIN_MEAN", m.prior_mean),
                env("MARGIN_SIGMA", m.prior_sigma),
            );
        }
        let scale: f64 = env("NOISE_SCALE", 1.0);
        c.noise_scale.ps *= scale;
        c.noise_scale.pcp *= scale;
        c.noise_scale.phi *= scale;
        return c;
    }
    let n = |p: Parameter, mean: f64, sigma: f64| FitParameter::nuisance(p, mean, sigma);
    let lumped = |name: &str| Parameter::Lumped(name.into());
    let base = ModelFitConfig::default();
    let mut parameters = vec![
        FitParameter::r_slope(),
        n(Parameter::BetaPs, 1.0, 0.115),
        n(Parameter::BetaL, 1.0, 0.115),
        n(Parameter::BetaCp, 1.0, 0.115),
    ];
    let margin = |mean, sigma| n(Parameter::MarginAfter, mean, sigma);
    match name {
        "bulk" => {}
        "base" => parameters.push(margin(1.0, 0.02)),
        "main" | "main0" => {
            parameters.push(if name == "main" {
                margin(0.98, 0.0115)
            } else {
                margin(1.0, 0.02)
            });
            parameters.extend([
                n(lumped("f_gain_m3_s_rad"), 1.0, 0.02),
                n(Parameter::KLs, 1.0, 0.017),
                n(Parameter::KLoadAfter, 1.0, 0.0115),
                n(lumped("k_ls_n_m"), 1.0, 0.02),
                n(lumped("cd"), 1.0, 0.02),
            ]);
        }
        other => panic!("unknown FIT `{other}`"),
    }
    let extra: String = env("EXTRA", String::new());
    for name in extra.split(',').filter(|s| !s.is_empty()) {
        parameters.push(match name {
            "k_load_before" => n(Parameter::KLoadBefore, 1.0, 0.0115),
            other => n(lumped(other), 1.0, 0.02),
        });
    }
    let scale: f64 = env("NOISE_SCALE", 1.0);
    let mut noise_scale = base.noise_scale;
    noise_scale.ps *= scale;
    noise_scale.pcp *= scale;
    noise_scale.phi *= scale * env("PHI_SCALE", 1.0);
    let gain_sigma = PerSignal::all(env("GAIN_SIGMA", base.gain_sigma.ps));
    let k: f64 = env("OFFSET_SCALE", 1.0);
    let offset_sigma = PerSignal {
        ps: k * base.offset_sigma.ps,
        pcp: k * base.offset_sigma.pcp,
        phi: k * base.offset_sigma.phi,
    };
    if let Some(fg) = parameters
        .iter_mut()
        .find(|p| p.parameter == lumped("f_gain_m3_s_rad"))
    {
        let s: f64 = env("F_GAIN_SIGMA", 0.02);
        *fg = n(lumped("f_gain_m3_s_rad"), 1.0, s);
    }
    ModelFitConfig {
        parameters,
        noise_scale,
        gain_sigma,
        offset_sigma,
        ..base
    }
}

fn mean_half_width(r: &TrialReport) -> f64 {
    let w: Vec<f64> = r
        .logs
        .iter()
        .filter_map(|l| l.interval.map(|(a, b)| (b - a) / 2.0))
        .collect();
    w.iter().sum::<f64>() / w.len().max(1) as f64
}

fn row(name: &str, level: Mismatch, r: &TrialReport, secs: f64, extra: &str) {
    println!(
        "| {name} | {level:?} | {:.3} | {:+.3} | {:.0} % | {:.3} | {} | {secs:.1} | {extra} |",
        r.rmse,
        r.bias,
        100.0 * r.coverage,
        mean_half_width(r),
        r.failures
    );
}

fn assess_ms(est: &(dyn StepEstimator + Sync)) -> f64 {
    let log = rig::run(&rig::RigConfig {
        steps: 10,
        seed: 40_000,
        ..rig::RigConfig::default()
    })
    .unwrap();
    let csv = log.to_csv(DaqDialect::Comma, PressureUnit::Psi);
    let params = PumpParams::default();
    let mut times = Vec::new();
    for _ in 0..3 {
        let started = Instant::now();
        let read = read_log("timing.csv", csv.as_bytes(), &ReadOptions::default()).unwrap();
        let analysis = analyse(&read, &params, &est.grid(), &AnalysisConfig::default()).unwrap();
        std::hint::black_box(assess(est, &analysis, &params, &ServiceLimit::default()).unwrap());
        times.push(started.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let logs: usize = env("LOGS", 50);
    let seed: u64 = env("SEED", 40_000);
    let fit: String = env("FIT", "default".to_string());
    let levels: String = env("LEVELS", "none,typical,harsh".to_string());
    let levels: Vec<Mismatch> = levels.split(',').map(|s| s.parse().unwrap()).collect();
    let started = Instant::now();
    let setup = DatasetConfig {
        samples: 3000,
        nuisance: Some(NuisanceRanges::of(Mismatch::Typical)),
        ..DatasetConfig::default()
    };
    // `CACHE`: a file to keep the trained inner estimator in between runs.
    let cache: String = env("CACHE", String::new());
    let cached = std::fs::read_to_string(&cache)
        .ok()
        .and_then(|t| pumpwatch_core::estimator::Estimator::from_json(&t).ok());
    let inner = match cached {
        Some(e) => e,
        None => {
            let ds = generate(&setup, &|_| {}, &AtomicBool::new(false)).unwrap();
            let e = train(
                &ds,
                &TrainConfig {
                    noise: Some(NoiseConfig::default()),
                    ..TrainConfig::default()
                },
                &|_| {},
                &AtomicBool::new(false),
            )
            .unwrap();
            if !cache.is_empty() {
                std::fs::write(&cache, e.to_json()).unwrap();
            }
            e
        }
    };
    eprintln!("trained in {:.1} s", started.elapsed().as_secs_f64());
    let mut est = ModelFitEstimator::new(inner.clone(), setup.clone(), fit_config(&fit)).unwrap();
    // The test interval: conformal on simulated steps with the rig's `typical` spread of
    // nuisance and transducer errors (gain σ 1 %, offset ±0.3 % of full scale) and white noise
    // of the size of the filtered ripple (0.04 MPa, 0.02°); seeds apart from the trials'.
    let cal: usize = env("CAL_SAMPLES", 100);
    if cal > 0 {
        let t = Instant::now();
        let noise = NoiseConfig::rig_instruments(Mismatch::Typical);
        est = est
            .with_simulated_test_interval(
                NuisanceRanges::of(Mismatch::Typical),
                &noise,
                cal,
                777,
                0.9,
            )
            .unwrap();
        println!(
            "test interval: ±{:.3} from {cal} simulated steps ({:.1} s)",
            est.test_half_width.unwrap().0,
            t.elapsed().as_secs_f64()
        );
    }
    println!(
        "{logs} logs per level from seed {seed}; fit `{fit}`: {}",
        est.config
            .parameters
            .iter()
            .map(|p| p.parameter.name())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "\n| estimator | mismatch | RMSE | bias | 90 % coverage | mean half-width | no estimate | s | fallbacks |\n|---|---|---|---|---|---|---|---|---|"
    );
    for &level in &levels {
        let mut config = TrialConfig {
            logs,
            seed,
            ..TrialConfig::default()
        };
        config.rig.mismatch = level;
        let params = PumpParams::default();
        let t = Instant::now();
        if env("PCA", 1) == 1 {
            let r = trial::run(
                &inner,
                &params,
                &config,
                &|_, _| {},
                &AtomicBool::new(false),
            );
            row(
                "PCA, nuisance set (start)",
                level,
                &r,
                t.elapsed().as_secs_f64(),
                "",
            );
        }
        let before = est.counts();
        let t = Instant::now();
        let r = trial::run(&est, &params, &config, &|_, _| {}, &AtomicBool::new(false));
        let after = est.counts();
        row(
            &format!("model fit `{fit}`"),
            level,
            &r,
            t.elapsed().as_secs_f64(),
            &format!("{} of {}", after.1 - before.1, after.0 - before.0),
        );
        if env("VERBOSE", 0) == 1 {
            for l in &r.logs {
                println!(
                    "  truth {:.3} est {:?} err {:+.3}",
                    l.truth,
                    l.estimate,
                    l.estimate.map_or(f64::NAN, |e| e - l.truth)
                );
            }
        }
    }
    for f in est.failures().iter().take(5) {
        println!("fallback: {f}");
    }
    if env("TIMING", 0) == 1 {
        println!(
            "\nassessment of one 10-step 10 kHz log (median of 3, this process's threads): PCA {:.0} ms, model fit {:.0} ms",
            assess_ms(&inner),
            assess_ms(&est)
        );
    }
}
