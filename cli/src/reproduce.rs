//! `pumpwatch reproduce model`: the thesis's model numbers next to this model's, printed as
//! Markdown and written into its own section of `docs/reproduction.md`.

use anyhow::Context;
use clap::{Args, ValueEnum};
use pumpwatch_core::analysis::{
    Feature, Parameter, SensitivitySetup, linearity_study, pole_study, sensitivity_table,
    table_3_1_points,
};
use pumpwatch_core::dataset::{Dataset, DatasetConfig, generate};
use pumpwatch_core::estimator::{
    Domain, Estimator, NoiseConfig, Ranking, TrainConfig, evaluate, train,
};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::linear::poles;
use pumpwatch_core::model::PumpModel;
use pumpwatch_core::params::{Factors, PumpParams};
use pumpwatch_core::reproduction::{
    EffectRow, ResponseSummary, effects, response, table_2_1, table_3_1, table_3_1_params,
};
use pumpwatch_core::scenario::StepTest;
use pumpwatch_core::steady::steady_state;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Study {
    /// Tables 2.1 and 3.1, the Chapter-4 scenario and the Section 4.1 effects.
    Model,
    /// Figs. 4.9, 4.13, 4.15, 4.16 and 4.21 (about a minute).
    Estimator,
    /// Tables 2.2 and 2.3, Fig. 3.1 and the pole movement of Figs. 3.2–3.5.
    Analysis,
    /// Chapter 5 on virtual-rig logs: filter cutoffs, noise augmentation, small steps (minutes).
    Experimental,
    /// Each estimator × rig mismatch level × signal set on labelled rig logs (minutes).
    Robustness,
}

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Which study.
    pub study: Study,
    /// The document to update (its section for this study is replaced).
    #[arg(long, value_name = "FILE", default_value = "docs/reproduction.md")]
    pub out: PathBuf,
    /// Only print; do not touch the document.
    #[arg(long)]
    pub no_write: bool,
}

pub fn run(args: ReproduceArgs) -> anyhow::Result<()> {
    let (name, markdown) = match args.study {
        Study::Model => ("model", model_tables()?),
        Study::Estimator => ("estimator", estimator_tables()?),
        Study::Analysis => ("analysis", analysis_tables()?),
        Study::Experimental => ("experimental", super::reproduce_experimental::tables()?),
        Study::Robustness => ("robustness", super::reproduce_robustness::tables()?),
    };
    let mut out = super::output::stdout();
    out.write_all(markdown.as_bytes())?;
    out.flush()?;
    if !args.no_write {
        write_section(&args.out, name, &markdown)?;
        eprintln!("wrote section `{name}` of {}", args.out.display());
    }
    Ok(())
}

/// Replace (or append) the section between this study's markers, keeping the rest of the file.
fn write_section(path: &Path, name: &str, body: &str) -> anyhow::Result<()> {
    let begin = format!("<!-- reproduce {name}: begin -->");
    let end = format!("<!-- reproduce {name}: end -->");
    let old = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            "# Reproduction of the thesis's numbers\n\nEach section is written by the command it names; edit the text around them, not inside.\n\n".to_string()
        }
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let section = format!("{begin}\n{body}{end}\n");
    let new = match (old.find(&begin), old.find(&end)) {
        (Some(a), Some(b)) if b > a => format!(
            "{}{}{}",
            &old[..a],
            section,
            &old[b + end.len()..].trim_start_matches('\n')
        ),
        _ => format!("{}\n\n{section}", old.trim_end()),
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, new).with_context(|| format!("cannot write {}", path.display()))
}

fn mpa(pa: f64) -> f64 {
    pa / 1e6
}

fn ms(s: Option<f64>) -> String {
    s.map_or("—".into(), |s| format!("{:.1}", s * 1e3))
}

fn model_tables() -> anyhow::Result<String> {
    let base = PumpParams::default();
    let mut md = String::new();
    writeln!(md, "## The pump model\n")?;
    let solver = pumpwatch_core::solve::SolverConfig::default();
    writeln!(
        md,
        "Made by `pumpwatch reproduce model` (defaults of `MODEL.md`, the default solver {} at rtol {:e}; features on a 4001-point grid, final values = exact steady states). \"Independent\" is the independent implementation quoted in `MODEL.md`.\n",
        solver.method, solver.rtol
    )?;
    table_2_1_point(&mut md, &base)?;
    table_3_1_states(&mut md, &base)?;
    chapter_4_step(&mut md, &base)?;
    effect_tables(&mut md, &base)?;
    Ok(md)
}

/// The Table 2.1 operating point and its step response.
fn table_2_1_point(md: &mut String, base: &PumpParams) -> anyhow::Result<()> {
    let t21 = table_2_1(base)?;
    let r = &t21.response;
    writeln!(
        md,
        "### Table 2.1 operating point (R_slope 1e-12 m³/(s·Pa), y_int 4e-6 m³/s; orifices solved for 17.4 L/min, P_s 3.5 → 16 MPa)\n"
    )?;
    writeln!(
        md,
        "| quantity | thesis | independent | this model |\n|---|---|---|---|"
    )?;
    writeln!(
        md,
        "| K_ls (m²) | 6.09e-6 (Table C.4) | 6.07e-6 | {:.4e} |",
        t21.k_ls_m2
    )?;
    writeln!(
        md,
        "| K_load before → after (m²) | — | — | {:.4e} → {:.4e} |",
        t21.k_load_m2.0, t21.k_load_m2.1
    )?;
    writeln!(
        md,
        "| margin P_s − P_L (MPa) | 1.0 | 1.007 | {:.3} |",
        mpa(r.margin_before_pa)
    )?;
    writeln!(
        md,
        "| load flow (L/min) | 17.4 | 17.4 | {:.2} |",
        r.load_flow_before_m3_s * 60_000.0
    )?;
    writeln!(
        md,
        "| P_s overshoot (%) | — | 17.5 | {:.1} |",
        r.ps.overshoot_percent
    )?;
    writeln!(
        md,
        "| P_s 10–90 % rise (ms) | — | 31 | {} |\n",
        ms(r.ps.rise_time_s)
    )?;

    Ok(())
}

/// The Table 3.1 steady states against the thesis's.
fn table_3_1_states(md: &mut String, base: &PumpParams) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Table 3.1 steady states (R_slope 7.443e-12, y_int 6.321e-6; K_load per point to hit the thesis's P_L)\n"
    )?;
    writeln!(
        md,
        "Each cell is model / thesis. Tolerance held (tests): 2 % on x_ls, 1 % on the rest.\n"
    )?;
    writeln!(
        md,
        "| point | x_ls (µm) | P_cp (MPa) | x_cp (mm) | P_L (MPa) | P_s (MPa) | K_load (m²) |\n|---|---|---|---|---|---|---|"
    )?;
    for p in table_3_1(base)? {
        let cells: Vec<String> = (0..5)
            .map(|i| format!("{:.3} / {}", p.model[i], p.thesis[i]))
            .collect();
        writeln!(
            md,
            "| {} | {} | {:.4e} |",
            p.name,
            cells.join(" | "),
            p.k_load_m2
        )?;
    }
    writeln!(md)?;

    Ok(())
}

/// The Chapter-4 step test at the Table 4.2 medians, with the linearised poles after the step.
fn chapter_4_step(md: &mut String, base: &PumpParams) -> anyhow::Result<()> {
    let test = StepTest::default();
    let med = response(base, &test)?;
    let after_model = PumpModel::new(base, test.k_load_after_m2);
    let after = steady_state(&after_model)?;
    let pole_text: Vec<String> = poles(&after_model, &after.state)
        .iter()
        .filter(|p| p.im_rad_s >= 0.0)
        .map(|p| {
            if p.im_rad_s > 0.0 {
                format!("{:.0} ± {:.0}j", p.re_per_s, p.im_rad_s)
            } else {
                format!("{:.0}", p.re_per_s)
            }
        })
        .collect();
    writeln!(md, "### Chapter-4 step test at the Table 4.2 medians\n")?;
    writeln!(md, "| quantity | independent | this model |\n|---|---|---|")?;
    writeln!(
        md,
        "| P_s before → after (MPa) | 3.41 → 15.63 | {:.2} → {:.2} |",
        mpa(med.ps.initial),
        mpa(med.ps.settled)
    )?;
    writeln!(
        md,
        "| load flow before (L/min) | 17.46 | {:.2} |",
        med.load_flow_before_m3_s * 60_000.0
    )?;
    writeln!(
        md,
        "| P_s overshoot (%) | 13.5 | {:.1} |",
        med.ps.overshoot_percent
    )?;
    writeln!(
        md,
        "| P_s 10–90 % rise (ms) | 34 | {} |",
        ms(med.ps.rise_time_s)
    )?;
    writeln!(
        md,
        "| P_cp before → after (MPa) | 2.02 → 5.75 | {:.2} → {:.2} |",
        mpa(med.pcp.initial),
        mpa(med.pcp.settled)
    )?;
    writeln!(
        md,
        "| φ before → after, peak (°) | 10.1 → 12.4, 17.3 | {:.1} → {:.1}, {:.1} |",
        med.phi.initial.to_degrees(),
        med.phi.settled.to_degrees(),
        med.phi.peak.to_degrees()
    )?;
    writeln!(
        md,
        "| linearised poles after the step (1/s) | −22 ± 36j, −178 ± 2555j, −2729, −4081 ± 10450j | {} |\n",
        pole_text.join(", ")
    )?;

    Ok(())
}

/// The leakage's and the bulk moduli's effects on the step response (Section 4.1).
fn effect_tables(md: &mut String, base: &PumpParams) -> anyhow::Result<()> {
    let leak: Vec<Factors> = [0.01, 0.5, 1.0, 1.5, 1.99]
        .map(|r| Factors {
            r_slope: r,
            ..Factors::default()
        })
        .to_vec();
    writeln!(
        md,
        "### Leakage effect (Section 4.1; independent: φ after 9.5° → 15.4°, P_cp after 5.91 → 5.61 MPa, overshoot 18 % → 8 %, rise 30 → 40 ms for Y_rslope 0.01 → 1.99)\n"
    )?;
    effect_table(md, "Y_rslope", &effects(base, &leak)?, |f| f.r_slope)?;

    let bps: Vec<Factors> = [0.8, 1.0, 1.2]
        .map(|b| Factors {
            beta_ps: b,
            ..Factors::default()
        })
        .to_vec();
    writeln!(
        md,
        "### Bulk-modulus effect, β_ps (independent: overshoot 15.4 % → 11.8 % for Y_bps 0.8 → 1.2)\n"
    )?;
    effect_table(md, "Y_bps", &effects(base, &bps)?, |f| f.beta_ps)?;
    let bl: Vec<Factors> = [0.8, 1.0, 1.2]
        .map(|b| Factors {
            beta_l: b,
            ..Factors::default()
        })
        .to_vec();
    writeln!(
        md,
        "### Bulk-modulus effect, β_l (independent: overshoot 11.8 % → 14.7 % for Y_bl 0.8 → 1.2)\n"
    )?;
    effect_table(md, "Y_bl", &effects(base, &bl)?, |f| f.beta_l)?;
    Ok(())
}

fn effect_table(
    md: &mut String,
    name: &str,
    rows: &[EffectRow],
    factor: impl Fn(&Factors) -> f64,
) -> std::fmt::Result {
    writeln!(
        md,
        "| {name} | φ after (°) | P_cp after (MPa) | P_s overshoot (%) | P_s rise (ms) |\n|---|---|---|---|---|"
    )?;
    for row in rows {
        let r: &ResponseSummary = &row.response;
        writeln!(
            md,
            "| {} | {:.2} | {:.3} | {:.1} | {} |",
            factor(&row.factors),
            r.phi.settled.to_degrees(),
            mpa(r.pcp.settled),
            r.ps.overshoot_percent,
            ms(r.ps.rise_time_s)
        )?;
    }
    writeln!(md)
}

/// An estimator trained on `ds` with `config`, without progress or cancelling.
fn fit(ds: &Dataset, config: TrainConfig) -> anyhow::Result<Estimator> {
    Ok(train(ds, &config, &|_| {}, &AtomicBool::new(false))?)
}

/// The signal sets the Chapter-4 figures compare.
fn signal_sets() -> Vec<(&'static str, Vec<Signal>)> {
    vec![
        ("Ps, Pcp, phi", Signal::ALL.to_vec()),
        ("Ps, Pcp", vec![Signal::Ps, Signal::Pcp]),
        ("phi", vec![Signal::Phi]),
        ("Ps", vec![Signal::Ps]),
    ]
}

fn estimator_tables() -> anyhow::Result<String> {
    let ds = generate(
        &DatasetConfig {
            samples: 1000,
            seed: 1,
            ..Default::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?;
    let mut md = String::new();
    writeln!(md, "## The estimator\n")?;
    writeln!(
        md,
        "Made by `pumpwatch reproduce estimator`: 1000 clean samples (seed 1, Table 4.2 box), 10-fold CV (seed 1), RMSE of Y_rslope; k chosen by the one-standard-error rule; noise = `MODEL.md`'s defaults (gain σ 0.05, bias ±0.2 MPa / ±0.2°, white noise σ 0.05 MPa / 0.05°). {} failed samples.\n",
        ds.failures.len()
    )?;
    let base = fit(&ds, TrainConfig::default())?;
    fig_4_9(&mut md, &base)?;
    fig_4_13(&mut md, &ds, &base)?;
    fig_4_15(&mut md, &ds)?;
    fig_4_16(&mut md, &ds)?;
    fig_4_21(&mut md, &ds)?;
    Ok(md)
}

/// Fig. 4.9: variance per principal component.
fn fig_4_9(md: &mut String, base: &Estimator) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Fig. 4.9: variance per principal component (all three signals, z-scored)\n"
    )?;
    writeln!(
        md,
        "| PC | variance (%) | cumulative (%) | abs. correlation with Y_rslope |\n|---|---|---|---|"
    )?;
    let mut cum = 0.0;
    for (j, (v, r)) in base
        .cv
        .explained_variance_ratio
        .iter()
        .zip(&base.cv.correlations)
        .take(10)
        .enumerate()
    {
        cum += v;
        writeln!(
            md,
            "| {} | {:.3} | {:.3} | {:.3} |",
            j + 1,
            v * 100.0,
            cum * 100.0,
            r
        )?;
    }
    writeln!(
        md,
        "\nIndependent implementation: PC 1 carries ~70 % of the variance and is the most leakage-correlated (|r| ≈ 0.99).\n"
    )?;

    Ok(())
}

/// Fig. 4.13: correlation-ranked against variance-ranked components.
fn fig_4_13(md: &mut String, ds: &Dataset, base: &Estimator) -> anyhow::Result<()> {
    let var = fit(
        ds,
        TrainConfig {
            ranking: Ranking::Variance,
            ..TrainConfig::default()
        },
    )?;
    writeln!(
        md,
        "### Fig. 4.13: correlation-ranked vs variance-ranked components\n"
    )?;
    writeln!(
        md,
        "| k | RMSE, correlation-ranked | RMSE, variance-ranked |\n|---|---|---|"
    )?;
    for k in [1, 2, 3, 4, 5, 6, 8, 10, 15, 20] {
        writeln!(
            md,
            "| {k} | {:.4} | {:.4} |",
            base.cv.at(k).map_or(f64::NAN, |p| p.rmse),
            var.cv.at(k).map_or(f64::NAN, |p| p.rmse)
        )?;
    }
    writeln!(
        md,
        "\nIndependent implementation: 0.064 at k = 1, 0.0013 at k = 10, below 0.01 from k = 4.\n"
    )?;

    Ok(())
}

/// Fig. 4.15: RMSE against k per signal set, time and frequency domain.
fn fig_4_15(md: &mut String, ds: &Dataset) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Fig. 4.15: RMSE vs k per signal set, time and frequency domain (clean)\n"
    )?;
    let ks = [1, 2, 3, 4, 5, 7, 10, 20, 50];
    writeln!(
        md,
        "| signals | domain | {} | first k < 0.01 |",
        ks.map(|k| format!("k={k}")).join(" | ")
    )?;
    writeln!(md, "|---|---|{}---|", "---|".repeat(ks.len()))?;
    for (name, set) in &signal_sets() {
        for domain in [Domain::Time, Domain::Frequency] {
            let e = fit(
                ds,
                TrainConfig {
                    signals: set.clone(),
                    domain,
                    ..TrainConfig::default()
                },
            )?;
            let cells: Vec<String> = ks
                .iter()
                .map(|&k| e.cv.at(k).map_or("—".into(), |p| format!("{:.4}", p.rmse)))
                .collect();
            let first =
                e.cv.points
                    .iter()
                    .find(|p| p.rmse < 0.01)
                    .map_or("—".into(), |p| p.k.to_string());
            writeln!(
                md,
                "| {name} | {domain:?} | {} | {first} |",
                cells.join(" | ")
            )?;
        }
    }
    writeln!(
        md,
        "\nIndependent implementation (time domain): {{Ps, Pcp}} below 0.01 from k = 5, {{phi}} from 2, {{Ps}} from 7. On clean data phi alone is as informative as all three; the advantage of all three appears with noise (below).\n"
    )?;

    Ok(())
}

/// Fig. 4.16: RMSE against the training set's size.
fn fig_4_16(md: &mut String, ds: &Dataset) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Fig. 4.16: RMSE vs training-set size (clean, all three signals)\n"
    )?;
    writeln!(
        md,
        "| samples | k=2 | k=5 | k=10 | k=20 | best |\n|---|---|---|---|---|---|"
    )?;
    for n in [100, 200, 300, 500, 700, 1000] {
        let e = fit(&ds.truncated(n), TrainConfig::default())?;
        let at = |k: usize| e.cv.at(k).map_or("—".into(), |p| format!("{:.4}", p.rmse));
        let best =
            e.cv.points
                .iter()
                .map(|p| p.rmse)
                .fold(f64::INFINITY, f64::min);
        writeln!(
            md,
            "| {n} | {} | {} | {} | {} | {:.2e} |",
            at(2),
            at(5),
            at(10),
            at(20),
            best
        )?;
    }
    writeln!(md)?;

    Ok(())
}

/// Fig. 4.21: clean-trained against noise-trained estimators on noisy held-out samples.
fn fig_4_21(md: &mut String, ds: &Dataset) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Fig. 4.21: clean-trained vs noise-trained estimators on noisy held-out samples\n"
    )?;
    writeln!(
        md,
        "Trained on the first 800 samples, scored on the last 200 with noise of another seed.\n"
    )?;
    writeln!(
        md,
        "| signals | clean-trained (k) | noise-trained (k) | noise-trained CV RMSE | 90 % interval ± | CV coverage |\n|---|---|---|---|---|---|"
    )?;
    let (train_ds, test_ds) = ds.split_at(800);
    let test_noise = Some(NoiseConfig {
        seed: 999,
        ..NoiseConfig::default()
    });
    for (name, set) in &signal_sets() {
        let clean = fit(
            &train_ds,
            TrainConfig {
                signals: set.clone(),
                ..TrainConfig::default()
            },
        )?;
        let noisy = fit(
            &train_ds,
            TrainConfig {
                signals: set.clone(),
                noise: Some(NoiseConfig::default()),
                ..TrainConfig::default()
            },
        )?;
        let p = noisy.cv.at(noisy.k).expect("chosen k is on the curve");
        writeln!(
            md,
            "| {name} | {:.3} ({}) | {:.4} ({}) | {:.4} | {:.4} | {:.1} % |",
            evaluate(&clean, &test_ds, test_noise),
            clean.k,
            evaluate(&noisy, &test_ds, test_noise),
            noisy.k,
            p.rmse,
            p.interval_half_width,
            p.interval_coverage * 100.0
        )?;
    }
    writeln!(
        md,
        "\nIndependent implementation: best RMSE ≈ 0.03 for all three signals and ≈ 0.08 for {{Ps, Pcp}} with noise; clean-trained models fail on noisy samples (0.3 and far worse).\n"
    )?;
    Ok(())
}

fn analysis_tables() -> anyhow::Result<String> {
    let setup = SensitivitySetup::table_2_1()?;
    let mut md = String::new();
    writeln!(md, "## Model analysis\n")?;
    writeln!(
        md,
        "Made by `pumpwatch reproduce analysis`. Relative sensitivities (∂F/∂p)(p/F) by central differences p(1 ± {:e}) at the Table 2.1 operating point, solver 10³× tighter than the default; features on a 4001-point grid.\n",
        setup.relative_step
    )?;
    table_2_2(&mut md, &setup)?;
    table_2_3(&mut md, &setup)?;
    linearity_and_poles(&mut md)?;
    Ok(md)
}

/// Table 2.2: the pump pressure's sensitivities against the thesis's.
fn table_2_2(md: &mut String, setup: &SensitivitySetup) -> anyhow::Result<()> {
    let no = AtomicBool::new(false);
    // Table 2.2: thesis SR_os and SR_trise of P_s.
    let t22: [(Parameter, f64, f64); 10] = [
        (Parameter::BetaPs, -0.5525, 42.2388),
        (Parameter::BetaL, 0.3555, -198.3778),
        (Parameter::BetaCp, -0.0272, 27.0820),
        (Parameter::VbPump, 0.5564, 38.9635),
        (Parameter::VbLoad, -0.4474, -184.7628),
        (Parameter::VCp, 0.0092, -4.7558),
        (Parameter::Rho, 0.1788, 38.6673),
        (Parameter::Cd, 0.4860, -71.3267),
        (Parameter::RSlope, -0.1160, -306.0437),
        (Parameter::KLs, -0.2732, -28.4740),
    ];
    let t = sensitivity_table(
        setup,
        Parameter::TABLE_2_2,
        &[Feature::PsOvershoot, Feature::PsRise],
        &|_| {},
        &no,
    )?;
    writeln!(md, "### Table 2.2: pump-pressure response\n")?;
    writeln!(
        md,
        "| parameter | SR_os model | SR_os thesis | sign agrees | SR_trise model | SR_trise thesis |\n|---|---|---|---|---|---|"
    )?;
    for (row, (p, os, tr)) in t.rows.iter().zip(t22) {
        debug_assert_eq!(row.parameter, p);
        let agree = if row.sensitivity[0].signum() == os.signum() {
            "yes"
        } else {
            "**no**"
        };
        writeln!(
            md,
            "| {} | {:+.4} | {:+.4} | {agree} | {:+.4} | {:+.4} |",
            p.symbol(),
            row.sensitivity[0],
            os,
            row.sensitivity[1],
            tr
        )?;
    }
    let mut model_rank: Vec<(&str, f64)> = t
        .rows
        .iter()
        .map(|r| (r.parameter.symbol(), r.sensitivity[0].abs()))
        .collect();
    model_rank.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut thesis_rank: Vec<(&str, f64)> = t22
        .iter()
        .map(|(p, os, _)| (p.symbol(), os.abs()))
        .collect();
    thesis_rank.sort_by(|a, b| b.1.total_cmp(&a.1));
    let names = |v: &[(&str, f64)]| {
        v.iter()
            .take(5)
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    };
    writeln!(
        md,
        "\nFive most sensitive (|SR_os|): model {}; thesis {}. Same five parameters. β and V of one volume enter only as β/V, so the model's sensitivities to β_ps and VB_pump (and β_l, VB_load) are equal and opposite; the thesis's differ by 1–25 %, which points at difference noise in its runs. The model's k_ls overshoot sign differs from the thesis (MODEL.md: not reproducible from the text), and the rise-time column is on no relative scale in the thesis (magnitudes like −198 for a dimensionless ratio), so only its signs can be compared.\n",
        names(&model_rank),
        names(&thesis_rank)
    )?;

    Ok(())
}

/// Table 2.3: the swashplate's sensitivities against the thesis's.
fn table_2_3(md: &mut String, setup: &SensitivitySetup) -> anyhow::Result<()> {
    let no = AtomicBool::new(false);
    let t23 = sensitivity_table(
        setup,
        &Parameter::TABLE_2_3,
        &[
            Feature::PhiOvershoot,
            Feature::PhiRise,
            Feature::PhiBefore,
            Feature::PhiAfter,
        ],
        &|_| {},
        &no,
    )?;
    let thesis23: [(f64, f64, f64, f64); 19] = [
        (-0.7925, 0.3338, 0.0005, -0.0010),
        (0.2010, 0.1315, 0.0002, 0.0018),
        (-0.0068, -0.6159, 0.0004, 0.0011),
        (0.7959, 0.6640, -0.0002, 0.0011),
        (-0.2142, -0.3027, 0.0001, 0.0018),
        (0.0032, -0.2834, 0.0005, 0.0000),
        (0.4371, -0.0715, -0.4872, -0.4720),
        (0.4059, -0.3114, 0.0003, -0.0003),
        (-0.0935, 1.0824, 0.0086, 0.0395),
        (-0.5956, 0.2702, 0.0008, 0.0025),
        (0.0508, -0.2010, 0.0002, 0.0018),
        (0.0153, 0.3781, 0.0002, -0.0004),
        (-0.1768, 0.4923, 0.0005, 0.0014),
        (0.0171, -0.1719, 0.0006, 0.0002),
        (0.7861, -1.4489, -0.9907, -0.9877),
        (0.0128, -0.0197, 0.0004, -0.0003),
        (-0.0309, 0.4919, 0.0005, -0.0001),
        (-0.0089, 0.4791, 0.0097, 0.0087),
        (0.1290, 0.4326, 0.0003, -0.0007),
    ];
    writeln!(md, "### Table 2.3: swashplate response (model / thesis)\n")?;
    writeln!(
        md,
        "| parameter | SR_os | SR_trise | SS1 | SS2 |\n|---|---|---|---|---|"
    )?;
    for (row, th) in t23.rows.iter().zip(thesis23) {
        let s = &row.sensitivity;
        writeln!(
            md,
            "| {} | {:+.4} / {:+.4} | {:+.4} / {:+.4} | {:+.4} / {:+.4} | {:+.4} / {:+.4} |",
            row.parameter.symbol(),
            s[0],
            th.0,
            s[1],
            th.1,
            s[2],
            th.2,
            s[3],
            th.3
        )?;
    }
    writeln!(
        md,
        "\nThe steady swash angles (SS1, SS2) agree: only ρ and f_gain matter (≈ −0.48 and ≈ −1.0). Overshoot signs agree except for k_ls (as in Table 2.2).\n"
    )?;

    Ok(())
}

/// Fig. 3.1 (the linearisation's error) and Figs. 3.2–3.5 (the dominant poles' movement).
fn linearity_and_poles(md: &mut String) -> anyhow::Result<()> {
    let no = AtomicBool::new(false);
    let lin = linearity_study(
        &PumpParams::default(),
        StepTest::default().k_load_before_m2,
        &[1e-1, 1e-2, 1e-3, 1e-4],
    )?;
    writeln!(
        md,
        "### Fig. 3.1: linearised vs nonlinear P_s response to a load step at the Chapter-4 start\n"
    )?;
    writeln!(
        md,
        "| relative K_load step | max error / max response |\n|---|---|"
    )?;
    for p in &lin {
        writeln!(md, "| {:e} | {:.2e} |", p.relative_step, p.relative_error)?;
    }
    let study = pole_study(
        &table_3_1_params(&PumpParams::default()),
        &table_3_1_points(),
        &|_| {},
        &no,
    )?;
    writeln!(
        md,
        "\n### Figs. 3.2–3.5: dominant-pole movement at the Table 3.1 operating points\n"
    )?;
    writeln!(
        md,
        "| point | P_L (MPa) | travel per unit Y_rslope (1/s) | per unit Y_bps (1/s) | ratio |\n|---|---|---|---|---|"
    )?;
    for m in &study.merit {
        writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} |",
            m.name,
            m.p_load_pa / 1e6,
            m.leakage_travel_per_s,
            m.beta_ps_travel_per_s,
            m.ratio
        )?;
    }
    writeln!(
        md,
        "\nRecommended test pressure: {} (highest leakage-to-bulk-modulus ratio). As in thesis Fig. 3.5 the dominant poles move more per unit leakage at IC5 than at IC1. Leakage factors 0.01 … 1.99 on R_slope 7.443e-12 m³/(s·Pa) (the Table 3.1 leakage); at IC4 and IC5 the largest leakage exceeds what full displacement can supply at the test flow, the swash settles on its stop and the dominant pole changes character, which inflates the travel there.\n",
        study.recommended
    )?;
    Ok(())
}
