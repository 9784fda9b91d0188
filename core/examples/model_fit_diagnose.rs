//! One rig log's step fits against the rig's truth: each fitted factor beside its true value.
//! `SEED=10003 LEVEL=typical FIT=main cargo run --release -p pumpwatch-core --example model_fit_diagnose`
use pumpwatch_core::assessment::{AnalysisConfig, analyse};
use pumpwatch_core::estimator::model_fit::{
    FitParameter, ModelFitConfig, ModelFitEstimator, Parameter,
};
use pumpwatch_core::log::{ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit};

mod common;
use common::{env, quick_inner};

fn main() {
    let (setup, inner) = quick_inner(300);
    let n = |p: Parameter, mean: f64, sigma: f64| FitParameter::nuisance(p, mean, sigma);
    let l = |s: &str| Parameter::Lumped(s.into());
    let mut parameters = ModelFitConfig::typical_parameters();
    let extra: String = env("EXTRA", String::new());
    for name in extra.split(',').filter(|s| !s.is_empty()) {
        parameters.push(match name {
            "k_load_before" => n(Parameter::KLoadBefore, 1.0, 0.0115),
            other => n(l(other), 1.0, 0.02),
        });
    }
    let mut config = ModelFitConfig {
        parameters,
        ..ModelFitConfig::default()
    };
    let scale: f64 = env("NOISE_SCALE", 1.0);
    config.noise_scale.ps *= scale;
    config.noise_scale.pcp *= scale;
    config.noise_scale.phi *= scale;
    let est = ModelFitEstimator::new(inner, setup.clone(), config).unwrap();
    let level: Mismatch = env("LEVEL", "typical".to_string()).parse().unwrap();
    let seed: u64 = env("SEED", 10_003);
    let y: f64 = env("Y", 1.0);
    let rc = rig::RigConfig {
        r_slope_factor: y,
        seed,
        steps: 4,
        sample_rate_hz: 5000.0,
        mismatch: level,
        ..rig::RigConfig::default()
    };
    let log = rig::run(&rc).unwrap();
    let t = &log.truth;
    let nom = PumpParams::default();
    let truth_of = |p: &Parameter| -> f64 {
        match p {
            Parameter::RSlope => t.factors.r_slope,
            Parameter::BetaPs => t.factors.beta_ps,
            Parameter::BetaL => t.factors.beta_l,
            Parameter::BetaCp => t.factors.beta_cp,
            Parameter::MarginAfter => 1.0 + t.margin_shift,
            Parameter::KLs => t.params_low.k_ls_orifice_m2 / nom.k_ls_orifice_m2,
            Parameter::KLoadBefore => t.k_load_m2.0 / rc.test.k_load_before_m2,
            Parameter::KLoadAfter => t.k_load_m2.1 / rc.test.k_load_after_m2,
            Parameter::Lumped(name) => {
                let v = serde_json::to_value(&t.params_low).unwrap()[name]
                    .as_f64()
                    .unwrap();
                let v0 = serde_json::to_value(&nom).unwrap()[name].as_f64().unwrap();
                v / v0
            }
        }
    };
    println!("calibration: {:?}", t.calibration);
    let mut all = serde_json::to_value(&t.params_low).unwrap();
    let nomv = serde_json::to_value(&nom).unwrap();
    let mut dev = Vec::new();
    for name in rig::PERTURBED {
        dev.push(format!(
            "{name} {:+.3}",
            all[name].as_f64().unwrap() / nomv[name].as_f64().unwrap() - 1.0
        ));
    }
    all["x"] = 0.into();
    println!("lumped deviations: {}", dev.join(", "));
    let csv = log.to_csv(DaqDialect::Comma, PressureUnit::Psi);
    let read = read_log("d.csv", csv.as_bytes(), &ReadOptions::default()).unwrap();
    let an = analyse(&read, &nom, &setup.grid, &AnalysisConfig::default()).unwrap();
    for w in &an.windows {
        if env("TRUTH", 0) == 1 {
            let theta: Vec<f64> = est
                .config
                .parameters
                .iter()
                .map(|p| truth_of(&p.parameter))
                .collect();
            let sim = est.simulate_at(&theta).unwrap();
            let meas = [
                w.sample.ps_pa.as_ref().unwrap(),
                w.sample.pcp_pa.as_ref().unwrap(),
                w.sample.phi_rad.as_ref().unwrap(),
            ];
            for (c, (m, x)) in meas.iter().zip(&sim).enumerate() {
                let (g, o) = (t.calibration[c].gain, t.calibration[c].offset);
                let r: Vec<f64> = m.iter().zip(x).map(|(a, b)| a - (g * b + o)).collect();
                let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
                let (imax, vmax) = r.iter().enumerate().fold((0, 0.0f64), |a, (i, v)| {
                    if v.abs() > a.1.abs() { (i, *v) } else { a }
                });
                let early: f64 = (r[..40].iter().map(|v| v * v).sum::<f64>() / 40.0).sqrt();
                let late: f64 =
                    (r[150..].iter().map(|v| v * v).sum::<f64>() / (r.len() - 150) as f64).sqrt();
                let mean_late: f64 = r[150..].iter().sum::<f64>() / (r.len() - 150) as f64;
                println!(
                    "  channel {c}: residual at truth rms {rms:.4e}, max {vmax:.4e} at {imax}, rms first 40 {early:.3e}, rms from 150 {late:.3e}, mean from 150 {mean_late:.3e}"
                );
                if env("DUMP", 0) == 1 {
                    println!(
                        "   {:?}",
                        r.iter()
                            .take(90)
                            .map(|v| format!("{v:.2e}"))
                            .collect::<Vec<_>>()
                    );
                }
            }
        }
        let start: f64 = env("START", y);
        match est.fit_from(&w.sample, start) {
            Ok(f) => {
                println!(
                    "step {}: Y {:.4} ± {:.4} (truth {:.3}), χ²/ν {:.2}, it {}, sims {}, channels {:?}",
                    w.step,
                    f.prediction.value,
                    (f.prediction.upper - f.prediction.value),
                    y,
                    f.reduced_chi2,
                    f.iterations,
                    f.simulations,
                    f.channels
                        .iter()
                        .map(|(g, o)| format!("{g:.4}/{o:.4e}"))
                        .collect::<Vec<_>>()
                );
                for (k, p) in est.config.parameters.iter().enumerate() {
                    let sd = f.covariance[k * f.values.len() + k].sqrt();
                    println!(
                        "   {:>18} fit {:.4} ± {:.4}  truth {:.4}",
                        p.parameter.name(),
                        f.values[k],
                        sd,
                        truth_of(&p.parameter)
                    );
                }
            }
            Err(e) => println!("step {}: {e}", w.step),
        }
        if env("ALL", 0) == 0 {
            break;
        }
    }
}
