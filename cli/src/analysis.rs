//! `pumpwatch sensitivity` and `pumpwatch poles`: the model-analysis studies of thesis 2.5 and
//! Ch. 3, as tables or JSON.

use super::output::{self, write_json};
use anyhow::Context;
use clap::Args;
use pumpwatch_core::analysis::{
    Feature, OperatingPoint, Parameter, SensitivitySetup, Vary, pole_study, sensitivity_table,
    step_study, table_3_1_points,
};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::reproduction::table_3_1_params;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// The names of `Feature::ALL`, for the help.
const FEATURES: &str = "ps-overshoot|ps-rise|phi-overshoot|phi-rise|phi-before|phi-after";

#[derive(Debug, Args)]
pub struct SensitivityArgs {
    /// Feature(s) to differentiate (repeatable; default: P_s overshoot and rise time).
    #[arg(long, value_name = FEATURES)]
    pub feature: Vec<Feature>,
    /// Use Table 2.3's 19 parameters (default: Table 2.2's 10).
    #[arg(long)]
    pub all_parameters: bool,
    /// Also print the step-size study (sensitivity vs relative step) for each parameter.
    #[arg(long)]
    pub step_study: bool,
    /// JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn sensitivity(args: SensitivityArgs) -> anyhow::Result<()> {
    let features = if args.feature.is_empty() {
        vec![Feature::PsOvershoot, Feature::PsRise]
    } else {
        args.feature
    };
    let parameters: &[Parameter] = if args.all_parameters {
        &Parameter::TABLE_2_3
    } else {
        Parameter::TABLE_2_2
    };
    let setup = SensitivitySetup::table_2_1()?;
    let table = sensitivity_table(
        &setup,
        parameters,
        &features,
        &|_| {},
        &AtomicBool::new(false),
    )?;
    let mut out = output::stdout();
    if args.json {
        write_json(&mut out, &table)?;
    } else {
        writeln!(
            out,
            "relative sensitivities (∂F/∂p)(p/F) at the Table 2.1 operating point, relative step {:e}",
            table.relative_step
        )?;
        writeln!(
            out,
            "{:<10} {}",
            "parameter",
            features
                .iter()
                .map(|f| format!("{:>14}", f.name()))
                .collect::<String>()
        )?;
        for row in &table.rows {
            writeln!(
                out,
                "{:<10} {}",
                row.parameter.symbol(),
                row.sensitivity
                    .iter()
                    .map(|s| format!("{s:>14.4}"))
                    .collect::<String>()
            )?;
        }
    }
    if args.step_study {
        out.flush()?;
        let steps = [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1];
        writeln!(
            out,
            "step-size study ({}): relative step → sensitivity",
            features[0].name()
        )?;
        for &p in parameters {
            let s = step_study(&setup, p, features[0], &steps)?;
            writeln!(
                out,
                "{:<10} {}",
                p.symbol(),
                s.iter()
                    .map(|(d, v)| format!(" {d:.0e}:{v:+.4}"))
                    .collect::<String>()
            )?;
            // Each parameter's study takes a while: show it when it is done.
            out.flush()?;
        }
    }
    out.flush()?;
    Ok(())
}

#[derive(Debug, Args)]
pub struct PolesArgs {
    /// JSON list of operating points `[{"name": "IC1", "p_load_pa": 3.019e6}, …]` (default: Table 3.1).
    #[arg(long, value_name = "FILE")]
    pub operating_points: Option<PathBuf>,
    /// Print only the loci for this factor.
    #[arg(long)]
    pub vary: Option<VaryArg>,
    /// JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum VaryArg {
    RSlope,
    BetaPs,
}

pub fn poles(args: PolesArgs) -> anyhow::Result<()> {
    let points: Vec<OperatingPoint> = match &args.operating_points {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| {
                format!(
                    "{}: expected [{{\"name\": …, \"p_load_pa\": …}}]",
                    path.display()
                )
            })?
        }
        None => table_3_1_points(),
    };
    let study = pole_study(
        &table_3_1_params(&PumpParams::default()),
        &points,
        &|_| {},
        &AtomicBool::new(false),
    )?;
    let mut out = output::stdout();
    if args.json {
        write_json(&mut out, &study)?;
        out.flush()?;
        return Ok(());
    }
    let show = |vary: Vary| {
        args.vary.is_none_or(|v| {
            matches!(
                (v, vary),
                (VaryArg::RSlope, Vary::RSlope) | (VaryArg::BetaPs, Vary::BetaPs)
            )
        })
    };
    for (vary, loci, label) in [
        (Vary::RSlope, &study.leakage, "Y_rslope"),
        (Vary::BetaPs, &study.beta_ps, "Y_bps"),
    ] {
        if !show(vary) {
            continue;
        }
        for l in loci {
            writeln!(
                out,
                "{} (P_L {:.2} MPa, K_load {:.4e} m²), dominant poles (1/s) as {label} varies:",
                l.point.name,
                l.point.p_load_pa / 1e6,
                l.k_load_m2
            )?;
            for (f, p) in l.factors.iter().zip(&l.poles) {
                writeln!(
                    out,
                    "  {label} {f:<5} {:>9.1} ± {:>8.1}j   next {:>9.1} ± {:>8.1}j",
                    p[0].re_per_s,
                    p[0].im_rad_s.abs(),
                    p[2].re_per_s,
                    p[2].im_rad_s.abs()
                )?;
            }
        }
    }
    writeln!(
        out,
        "figure of merit: dominant-pole travel per unit leakage factor / per unit β_ps factor"
    )?;
    for m in &study.merit {
        writeln!(
            out,
            "  {:<5} P_L {:>6.2} MPa  {:>7.2} 1/s per Y_rslope  {:>7.2} 1/s per Y_bps  ratio {:.2}",
            m.name,
            m.p_load_pa / 1e6,
            m.leakage_travel_per_s,
            m.beta_ps_travel_per_s,
            m.ratio
        )?;
    }
    writeln!(out, "recommended test pressure: {}", study.recommended)?;
    out.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_names_every_feature() {
        assert_eq!(FEATURES, Feature::ALL.map(Feature::name).join("|"));
    }
}
