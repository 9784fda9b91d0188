//! `pumpwatch train`: fit an estimator on a dataset — the PCA estimator (printing its CV table),
//! the model fit started from one, or the plateau baseline — and write the artifact.

use super::output::{self, write_json};
use super::{dataset_file, flags};
use anyhow::Context;
use clap::Args;
use pumpwatch_core::estimator::model_fit::{ModelFitEstimator, SIMULATED_INTERVAL_STEPS};
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{
    Artifact, Domain, EstimatorError, Method, NoiseConfig, TrainConfig, train,
};
use pumpwatch_core::grid::parse_signal_set;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset file (.json or .npz from `pumpwatch dataset`).
    #[arg(long, value_name = "FILE")]
    pub dataset: PathBuf,
    /// Signals to use, comma-separated: ps, pcp, phi.
    #[arg(long, default_value = "ps,pcp,phi")]
    pub signals: String,
    /// Use FFT magnitudes instead of time samples.
    #[arg(long)]
    pub freq: bool,
    /// Folds of the cross-validation.
    #[arg(long, value_name = "K", default_value_t = 10)]
    pub folds: usize,
    /// Largest number of components tried.
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub max_pcs: usize,
    /// Noise augmentation: a JSON file of NoiseConfig's fields, `default` for MODEL.md's, or
    /// `wide-offsets` for MODEL.md's with offsets of ±0.5 MPa and ±0.35° (recommended with a
    /// `--nuisance harsh` training set).
    #[arg(long, value_name = "FILE|default|wide-offsets")]
    pub noise: Option<String>,
    /// Where to write the estimator (JSON).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Train local experts too: N estimators, each on the samples of one band of the leakage,
    /// blended by the global estimate (`docs/estimator.md`; 8 is the default estimator's).
    #[arg(long, value_name = "N")]
    pub local: Option<usize>,
    /// Blend the plateau baseline (fitted on the same set) into each step's estimate with this
    /// share, in (0, 1] (the default estimator's: 0.5; reads ps and phi).
    #[arg(long, value_name = "W")]
    pub plateau_weight: Option<f64>,
    /// Which estimator: `pca` (thesis Ch. 4), `model-fit` (the PCA estimator, then
    /// Levenberg–Marquardt on the pump model started from it, its test interval from 100
    /// simulated steps) or `plateau` (the steady-state flow balance; reads ps and phi).
    #[arg(long, default_value = "pca", value_parser = method_parser())]
    pub method: Method,
}

fn method_parser() -> impl clap::builder::TypedValueParser<Value = Method> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(["pca", "model-fit", "plateau"])
        .map(|s| s.parse::<Method>().expect("one of the possible values"))
}

/// The train config's fields that come from flags.
const FLAGS: &[(&str, &str)] = &[
    ("signals", "--signals"),
    ("folds", "--folds"),
    ("max_pcs", "--max-pcs"),
    ("local.experts", "--local"),
    ("plateau_weight", "--plateau-weight"),
];

pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let ds = dataset_file::read(&args.dataset)?;
    if args.method == Method::Plateau {
        return plateau(&args, &ds);
    }
    let noise = match args.noise.as_deref() {
        None => None,
        Some("default") => Some(NoiseConfig::default()),
        Some("wide-offsets") => Some(NoiseConfig::wide_offsets()),
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("cannot read {path}"))?;
            Some(
                serde_json::from_str::<NoiseConfig>(&text)
                    .with_context(|| format!("{path}: noise config"))?,
            )
        }
    };
    let config = TrainConfig {
        signals: parse_signal_set(&args.signals).map_err(anyhow::Error::msg)?,
        domain: if args.freq {
            Domain::Frequency
        } else {
            Domain::Time
        },
        folds: args.folds,
        max_pcs: args.max_pcs,
        noise,
        local: args
            .local
            .map(|experts| pumpwatch_core::estimator::LocalConfig {
                experts,
                ..Default::default()
            }),
        plateau_weight: args.plateau_weight,
        ..TrainConfig::default()
    };
    let started = std::time::Instant::now();
    let est = train(&ds, &config, &|_| {}, &AtomicBool::new(false)).map_err(|err| match &err {
        EstimatorError::InvalidConfig { field, reason } => {
            flags::core_field(FLAGS, field, reason).unwrap_or_else(|| err.into())
        }
        _ => err.into(),
    })?;
    let table: Vec<_> = est
        .cv
        .points
        .iter()
        .map(|p| serde_json::json!({"k": p.k, "rmse": p.rmse, "rmse_se": p.rmse_se, "interval_half_width": p.interval_half_width, "interval_coverage": p.interval_coverage}))
        .collect();
    let mut out = output::stdout();
    write_json(&mut out, &table)?;
    out.flush()?;
    let chosen = est.cv.at(est.k).context("chosen k is on the curve")?;
    eprintln!(
        "trained on {} samples ({}) in {:.2} s: k = {} ({}), CV RMSE of Y_rslope {:.4}, {:.0} % interval ± {:.4} (CV coverage {:.1} %); best k {} with RMSE {:.4}. Wrote {} (hash {}).",
        est.cv.samples,
        args.signals,
        started.elapsed().as_secs_f64(),
        est.k,
        est.cv.rule,
        chosen.rmse,
        est.training.interval_level * 100.0,
        chosen.interval_half_width,
        chosen.interval_coverage * 100.0,
        est.cv.best_k,
        est.cv.at(est.cv.best_k).map_or(f64::NAN, |p| p.rmse),
        args.out.display(),
        &est.content_hash[..12]
    );
    let artifact = if args.method == Method::ModelFit {
        eprintln!(
            "the model fit from it: its test interval from fitting {SIMULATED_INTERVAL_STEPS} simulated steps …"
        );
        let fit_started = std::time::Instant::now();
        let fit = ModelFitEstimator::standard(
            est.clone(),
            &ds.config,
            config.interval_level,
            config.seed,
        )
        .context("the model fit cannot be made")?;
        let (h, level) = fit
            .test_half_width
            .unwrap_or((f64::NAN, config.interval_level));
        let artifact = Artifact::ModelFit(Box::new(fit), None);
        eprintln!(
            "model fit ({} parameters) in {:.1} s: {:.0} % test interval ± {h:.4} on simulated steps. Wrote {} (hash {}).",
            pumpwatch_core::estimator::model_fit::ModelFitConfig::default()
                .parameters
                .len(),
            fit_started.elapsed().as_secs_f64(),
            level * 100.0,
            args.out.display(),
            &artifact.content_hash()[..12]
        );
        artifact
    } else {
        Artifact::Pca(est.clone())
    };
    std::fs::write(&args.out, artifact.to_json())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    if let Some(branch) = est.nominal.as_deref() {
        let b = &branch.estimator;
        eprintln!(
            "nominal branch on {} samples of the nominal pump: k = {}, CV RMSE {:.4}, interval ± {:.4} (steps the type's model explains to within the noise are read by it).",
            b.cv.samples,
            b.k,
            b.cv.at(b.k).map_or(f64::NAN, |p| p.rmse),
            b.interval_half_width
        );
    }
    Ok(())
}

/// `--method plateau`: the flow balance's line fitted on the set, and its interval.
fn plateau(args: &TrainArgs, ds: &pumpwatch_core::dataset::Dataset) -> anyhow::Result<()> {
    let signals = parse_signal_set(&args.signals).map_err(anyhow::Error::msg)?;
    anyhow::ensure!(
        signals.contains(&pumpwatch_core::grid::Signal::Ps)
            && signals.contains(&pumpwatch_core::grid::Signal::Phi),
        "invalid value for '--signals': the plateau baseline reads the pump pressure and the swash angle (ps and phi), got '{}'",
        args.signals
    );
    let level = TrainConfig::default().interval_level;
    let est = PlateauEstimator::calibrated(&ds.config.params, ds, level)
        .context("the pump type's steady state cannot be found")?;
    let artifact = Artifact::Plateau(est.clone(), None);
    std::fs::write(&args.out, artifact.to_json())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!(
        "plateau baseline on {} samples: Y_rslope = {:.4} + {:.4} × the flow-balance ratio, RMSE {:.4} on the set, {:.0} % interval ± {:.4}. Wrote {} (hash {}).",
        ds.len(),
        est.line.0,
        est.line.1,
        est.training_rmse.unwrap_or(f64::NAN),
        est.interval_level * 100.0,
        est.interval_half_width,
        args.out.display(),
        &artifact.content_hash()[..12]
    );
    Ok(())
}
