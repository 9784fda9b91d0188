//! `pumpwatch reproduce model`: the thesis's model numbers next to this model's, printed as
//! Markdown and written into its own section of `docs/reproduction.md`.

use anyhow::Context;
use clap::{Args, ValueEnum};
use pumpwatch_core::linear::poles;
use pumpwatch_core::model::{P_CP, P_S, PumpModel};
use pumpwatch_core::params::{Factors, PumpParams};
use pumpwatch_core::reproduction::{
    EffectRow, ResponseSummary, effects, response, table_2_1, table_3_1,
};
use pumpwatch_core::scenario::StepTest;
use pumpwatch_core::steady::steady_state;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Study {
    /// Tables 2.1 and 3.1, the Chapter-4 scenario and the Section 4.1 effects.
    Model,
}

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Which study.
    pub study: Study,
    /// The document to update (its section for this study is replaced).
    #[arg(long, default_value = "docs/reproduction.md")]
    pub out: PathBuf,
    /// Only print; do not touch the document.
    #[arg(long)]
    pub no_write: bool,
}

pub fn run(args: ReproduceArgs) -> anyhow::Result<()> {
    let (name, markdown) = match args.study {
        Study::Model => ("model", model_tables()?),
    };
    print!("{markdown}");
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
        _ => format!("{}\n{}", old.trim_end(), format!("\n{section}")),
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
    writeln!(
        md,
        "Made by `pumpwatch reproduce model` (defaults of `MODEL.md`, diffsol BDF, rtol 1e-6; features on a 4001-point grid, final values = exact steady states). \"Independent\" is the independent implementation quoted in `MODEL.md`.\n"
    )?;

    let t21 = table_2_1(&base)?;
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
    for p in table_3_1(&base)? {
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

    let test = StepTest::default();
    let med = response(&base, &test)?;
    let after_model = PumpModel::new(&base, test.k_load_after_m2);
    let after = steady_state(&after_model)?;
    let pole_text: Vec<String> = poles(&after_model, &after.state)
        .iter()
        .filter(|p| p.im >= 0.0)
        .map(|p| {
            if p.im > 0.0 {
                format!("{:.0} ± {:.0}j", p.re, p.im)
            } else {
                format!("{:.0}", p.re)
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
    effect_table(&mut md, "Y_rslope", &effects(&base, &leak)?, |f| f.r_slope)?;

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
    effect_table(&mut md, "Y_bps", &effects(&base, &bps)?, |f| f.beta_ps)?;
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
    effect_table(&mut md, "Y_bl", &effects(&base, &bl)?, |f| f.beta_l)?;
    let _ = (P_S, P_CP);
    Ok(md)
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
