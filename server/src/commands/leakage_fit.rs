//! `pumpwatch leakage-fit LOG`: the steady-state leakage line of Appendix C.1 — case-drain flow
//! against pump pressure at several levels → R_slope and y_int, with R² and residuals.

use super::flags::positive;
use super::log_args::read_file;
use super::output::{self, write_json};
use clap::Args;
use pumpwatch_core::leakage::{LeakageFitOptions, fit_leakage};
use pumpwatch_core::log::ReadOptions;
use pumpwatch_core::params::R_SLOPE_MEDIAN_M3_S_PA;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct LeakageFitArgs {
    /// The log: one long recording with pressure plateaus, or a table of one row per level.
    pub log: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Sample rate, Hz, for a recording without a time column.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true, value_parser = positive("Hz"))]
    pub rate: Option<f64>,
}

pub fn run(args: LeakageFitArgs) -> anyhow::Result<()> {
    let options = ReadOptions {
        sample_rate_hz: args.rate,
        ..ReadOptions::for_leakage_fit()
    };
    let log = read_file(&args.log, &options)?;
    let fit = fit_leakage(&log, &LeakageFitOptions::default())?;
    let mut out = output::stdout();
    if args.json {
        write_json(&mut out, &fit)?;
        out.flush()?;
        return Ok(());
    }
    let lpm = |q: f64| q * 60_000.0;
    writeln!(
        out,
        "{}: R_slope {:.4e} m³/(s·Pa) (Y_rslope {:.3}), y_int {:.4e} m³/s ({:.3} L/min), R² {:.4}, RMSE {:.4} L/min over {} levels",
        log.source,
        fit.r_slope_m3_s_pa,
        fit.r_slope_m3_s_pa / R_SLOPE_MEDIAN_M3_S_PA,
        fit.y_int_m3_s,
        lpm(fit.y_int_m3_s),
        fit.r_squared,
        lpm(fit.rmse_m3_s),
        fit.levels.len()
    )?;
    writeln!(
        out,
        "  pressure        flow          residual     temperature  samples"
    )?;
    for l in &fit.levels {
        writeln!(
            out,
            "  {:>7.3} MPa  {:>8.4} L/min  {:>+8.4} L/min  {:>11}  {}",
            l.pressure_pa / 1e6,
            lpm(l.flow_m3_s),
            lpm(l.residual_m3_s),
            l.temperature_k
                .map_or("–".into(), |k| format!("{:.1} °C", k - 273.15)),
            l.samples
        )?;
    }
    out.flush()?;
    Ok(())
}
