//! `pumpwatch rig`: write a labelled step-test log from the virtual test rig, and its truth.

use super::flags::{self, positive};
use anyhow::Context;
use clap::Args;
use pumpwatch_core::params::R_SLOPE_MEDIAN_M3_S_PA;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit, RigConfig, RigError};
use std::path::{Path, PathBuf};

/// What `--units`, `--dialect` and `--mismatch` take, for the help (the core parses them).
const UNITS: &str = "psi|bar|mpa";
const DIALECTS: &str = "comma|semicolon-decimal-comma|tab";
pub(super) const MISMATCHES: &str = "none|typical|harsh";

/// The pump's true leakage, one way or the other.
#[derive(Debug, Args)]
#[group(required = true, multiple = false)]
pub struct Leakage {
    /// The pump's true leakage conductance R_slope, m³/(s·Pa) (e.g. 1.06e-11, pump 165).
    #[arg(
        long,
        value_name = "R",
        allow_negative_numbers = true,
        value_parser = positive("m³/(s·Pa)")
    )]
    pub r_slope: Option<f64>,
    /// Or its leakage factor Y_rslope (R_slope / 5.965e-12 m³/(s·Pa)).
    #[arg(
        long,
        value_name = "F",
        allow_negative_numbers = true,
        value_parser = positive(flags::FACTOR)
    )]
    pub r_slope_factor: Option<f64>,
}

#[derive(Debug, Args)]
pub struct RigArgs {
    #[command(flatten)]
    pub leakage: Leakage,
    /// Serial number written into the log.
    #[arg(long, value_name = "S", default_value = "RIG-0001")]
    pub serial: String,
    /// Seed of every random draw.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Rising load steps (each followed by a falling one).
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub steps: usize,
    /// Sample rate, Hz.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 10_000.0,
        allow_negative_numbers = true,
        value_parser = positive("Hz")
    )]
    pub rate: f64,
    /// Log length, s (default: the steps plus 0.8 s).
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = positive("s"))]
    pub duration: Option<f64>,
    /// Time between consecutive (opposite) steps, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1.0,
        allow_negative_numbers = true,
        value_parser = positive("s")
    )]
    pub half_period: f64,
    /// Pressure unit written.
    #[arg(long, value_name = UNITS, default_value = "psi")]
    pub units: PressureUnit,
    /// CSV dialect: `,` between fields; `;` between fields and `,` in numbers; or tabs.
    #[arg(long, value_name = DIALECTS, default_value = "comma")]
    pub dialect: DaqDialect,
    /// Distance of the rig's pump and instruments from the model.
    #[arg(long, value_name = MISMATCHES, default_value = "typical")]
    pub mismatch: Mismatch,
    /// Parameter file of the nominal pump (TOML or JSON).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Where to write the log; the truth goes beside it as `<stem>.truth.json`.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// `LOG.csv` → `LOG.truth.json`.
pub fn truth_path(log: &Path) -> PathBuf {
    let stem = log
        .file_stem()
        .map_or_else(Default::default, |s| s.to_os_string());
    let mut name = stem;
    name.push(".truth.json");
    log.with_file_name(name)
}

pub fn run(args: RigArgs) -> anyhow::Result<()> {
    // The rig config's fields that come from flags.
    let r_slope_flag = if args.leakage.r_slope.is_some() {
        "--r-slope"
    } else {
        "--r-slope-factor"
    };
    let flags = [
        ("r_slope_factor", r_slope_flag),
        ("sample_rate_hz", "--rate"),
        ("steps", "--steps"),
        ("duration_s", "--duration"),
        ("half_period_s", "--half-period"),
    ];
    let factor = match (args.leakage.r_slope, args.leakage.r_slope_factor) {
        (Some(r), _) => r / R_SLOPE_MEDIAN_M3_S_PA,
        (None, Some(f)) => f,
        (None, None) => anyhow::bail!("give --r-slope or --r-slope-factor"),
    };
    let nominal = match &args.params {
        Some(p) => super::params_file::read_params(p)?,
        None => Default::default(),
    };
    let config = RigConfig {
        r_slope_factor: factor,
        serial: args.serial,
        seed: args.seed,
        steps: args.steps,
        sample_rate_hz: args.rate,
        duration_s: args.duration,
        half_period_s: args.half_period,
        mismatch: args.mismatch,
        nominal,
        ..RigConfig::default()
    };
    let log = rig::run(&config).map_err(|err| match &err {
        RigError::InvalidConfig { field, reason } => {
            flags::core_field(&flags, field, reason).unwrap_or_else(|| err.into())
        }
        _ => err.into(),
    })?;
    let csv = log.to_csv(args.dialect, args.units);
    std::fs::write(&args.out, &csv)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let truth = truth_path(&args.out);
    std::fs::write(&truth, serde_json::to_string_pretty(&log.truth)?)
        .with_context(|| format!("cannot write {}", truth.display()))?;
    let t = &log.truth;
    eprintln!(
        "wrote {} ({:.1} s at {} Hz, {} steps, {:.1} MB) and {}: R_slope {:.3e} m³/(s·Pa) (Y_rslope {:.3}), β factors {:.3}/{:.3}/{:.3}, mismatch {:?}",
        args.out.display(),
        t.duration_s,
        t.sample_rate_hz,
        t.steps.len(),
        csv.len() as f64 / 1e6,
        truth.display(),
        t.r_slope_m3_s_pa,
        t.factors.r_slope,
        t.factors.beta_ps,
        t.factors.beta_l,
        t.factors.beta_cp,
        t.mismatch
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choices_the_help_names_are_what_the_core_reads() {
        for name in UNITS.split('|') {
            assert!(name.parse::<PressureUnit>().is_ok(), "{name}");
        }
        for name in DIALECTS.split('|') {
            assert!(name.parse::<DaqDialect>().is_ok(), "{name}");
        }
        for name in MISMATCHES.split('|') {
            assert!(name.parse::<Mismatch>().is_ok(), "{name}");
        }
    }
}
