//! Identifiability of the model fit's parameters: finite-difference sensitivities of one step's
//! windows (noise-scaled, transducer gain/offset projected out) at the nominal pump, each column
//! scaled by the parameter's typical spread; their correlation with the leakage column, the
//! leakage bias a one-σ deviation causes when the parameter is held, and the leakage's posterior
//! σ with priors. `cargo run --release -p pumpwatch-core --example model_fit_study`
use nalgebra::DMatrix;
use pumpwatch_core::estimator::GridSample;
use pumpwatch_core::estimator::model_fit::{
    FitParameter, ModelFitConfig, ModelFitEstimator, Parameter,
};

mod common;

fn main() {
    let (setup, inner) = common::quick_inner(200);
    // (parameter, typical spread σ, mean)
    let mut cands: Vec<(Parameter, f64)> = vec![
        (Parameter::RSlope, 0.1),
        (Parameter::BetaPs, 0.058),
        (Parameter::BetaL, 0.058),
        (Parameter::BetaCp, 0.058),
        (Parameter::MarginAfter, 0.0115),
        (Parameter::KLs, 0.017),
        (Parameter::KLoadBefore, 0.0115),
        (Parameter::KLoadAfter, 0.0115),
    ];
    for n in pumpwatch_core::rig::PERTURBED {
        cands.push((Parameter::Lumped(n.to_string()), 0.02));
    }
    for &(gains, label) in &[(true, "gain/offset projected"), (false, "gain/offset held")] {
        for y in [0.3, 1.0, 1.7] {
            let mut config = ModelFitConfig {
                parameters: cands
                    .iter()
                    .map(|(p, s)| {
                        if *p == Parameter::RSlope {
                            FitParameter::r_slope()
                        } else {
                            FitParameter::nuisance(p.clone(), 1.0, *s)
                        }
                    })
                    .collect(),
                ..ModelFitConfig::default()
            };
            if !gains {
                config.gain_sigma = pumpwatch_core::estimator::PerSignal::all(0.0);
                config.offset_sigma = pumpwatch_core::estimator::PerSignal::all(0.0);
            }
            let est = ModelFitEstimator::new(inner.clone(), setup.clone(), config).unwrap();
            let mut theta: Vec<f64> = vec![1.0; cands.len()];
            theta[0] = y;
            let sim = est.simulate_at(&theta).unwrap();
            let sample = GridSample {
                grid: setup.grid,
                ps_pa: Some(sim[0].clone()),
                pcp_pa: Some(sim[1].clone()),
                phi_rad: Some(sim[2].clone()),
            };
            let j = est.jacobian(&sample, &theta).unwrap();
            // Data rows only (drop the prior rows: last ones).
            let nd = j.nrows() - (cands.len() - 1);
            let j = j.rows(0, nd).into_owned();
            let mut js = j.clone();
            for (k, (_, s)) in cands.iter().enumerate() {
                let s = if k == 0 { 0.1 } else { *s };
                let c = js.column(k) * s;
                js.set_column(k, &c);
            }
            let jy = js.column(0).into_owned();
            println!(
                "\n## Y = {y}, {label}: column norms (per typical σ; Y per 0.1), corr with Y, Y bias if held (per +1σ)"
            );
            let mut rows = Vec::new();
            for (k, cand) in cands.iter().enumerate() {
                let c = js.column(k);
                let corr = c.dot(&jy) / (c.norm() * jy.norm());
                let bias = -0.1 * c.dot(&jy) / jy.norm_squared();
                rows.push((cand.0.name(), c.norm(), corr, bias));
            }
            rows.sort_by(|a, b| b.3.abs().total_cmp(&a.3.abs()));
            for (n, norm, corr, bias) in rows {
                println!("{n:>18} {norm:10.2} {corr:+.3} {bias:+.4}");
            }
            // Posterior σ of Y (noise-scale units) with unit priors on the scaled nuisance:
            let p = cands.len();
            let mut a = js.transpose() * &js;
            for k in 1..p {
                a[(k, k)] += 1.0;
            }
            let inv = a.clone().try_inverse().unwrap();
            println!(
                "posterior σ_Y, all nuisance free with priors: {:.4}; Y alone: {:.5}",
                0.1 * inv[(0, 0)].sqrt(),
                0.1 / jy.norm()
            );
            // Subsets: Y + each nuisance free (no prior): posterior σ_Y
            let sub = |idx: &[usize], prior: bool| -> f64 {
                let m = DMatrix::from_fn(idx.len(), idx.len(), |i, k| {
                    a[(idx[i], idx[k])]
                        - if !prior && i == k && idx[i] != 0 {
                            1.0
                        } else {
                            0.0
                        }
                });
                0.1 * m.try_inverse().map_or(f64::NAN, |v| v[(0, 0)].sqrt())
            };
            for (k, cand) in cands.iter().enumerate().skip(1) {
                print!("{}:{:.4} ", cand.0.name(), sub(&[0, k], false));
            }
            println!("  (σ_Y with Y and that one free, no prior)");
        }
    }
}
