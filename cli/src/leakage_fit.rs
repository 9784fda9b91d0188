//! `pumpwatch leakage-fit LOG`: the steady-state leakage line of Appendix C.1 — case-drain flow
//! against pump pressure at several levels → R_slope and y_int, with R² and residuals.

use super::flags::positive;
use super::log_args::{read_file, read_options_file};
use super::oil_args::OilArgs;
use super::output::{self, write_json};
use clap::Args;
use pumpwatch_core::leakage::{LeakageError, LeakageFitOptions, fit_leakage};
use pumpwatch_core::log::{PSI_PA, ReadOptions};
use pumpwatch_core::oil::CELSIUS_ZERO_K;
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
    /// How to read the log, as for `inspect` (docs/logs.md): a JSON list of column mappings, or
    /// an object of read options. Ps and the case-drain flow must be read; the fit's own
    /// defaults (at least 3 rows, a table read at one row per second) stay unless it sets them.
    #[arg(long, value_name = "FILE")]
    pub mapping: Option<PathBuf>,
    /// Which block of rows to read, 1-based, in a file that holds several (`inspect` lists
    /// them).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub block: Option<u32>,
    /// Temperature bands fitted on their own once normalised (with an oil), K wide.
    #[arg(long, value_name = "K", default_value_t = 10.0, value_parser = positive("K"))]
    pub temperature_band: f64,
    #[command(flatten)]
    pub oil: OilArgs,
}

pub fn run(args: LeakageFitArgs) -> anyhow::Result<()> {
    let fit_defaults = ReadOptions::for_leakage_fit();
    let options = match &args.mapping {
        Some(path) => {
            let given = read_options_file(path)?;
            let defaults = ReadOptions::default();
            ReadOptions {
                required: fit_defaults.required.clone(),
                min_samples: if given.min_samples == defaults.min_samples {
                    fit_defaults.min_samples
                } else {
                    given.min_samples
                },
                fallback_sample_rate_hz: given
                    .fallback_sample_rate_hz
                    .or(fit_defaults.fallback_sample_rate_hz),
                sample_rate_hz: args.rate.or(given.sample_rate_hz),
                ..given
            }
        }
        None => ReadOptions {
            sample_rate_hz: args.rate,
            ..fit_defaults
        },
    };
    let options = ReadOptions {
        block: args.block.map(|b| b as usize).or(options.block),
        ..options
    };
    let log = read_file(&args.log, &options)?;
    let oil = args.oil.reference()?;
    let fit_options = LeakageFitOptions {
        oil: oil.map(|o| o.oil),
        reference_temperature_k: oil
            .map_or(LeakageFitOptions::default().reference_temperature_k, |o| {
                o.reference_temperature_k
            }),
        temperature_band_k: args.temperature_band,
        ..LeakageFitOptions::default()
    };
    let fit = fit_leakage(&log, &fit_options).map_err(|err| {
        anyhow::anyhow!("{}: leakage fit: {}", args.log.display(), describe(&err))
    })?;
    let mut out = output::stdout();
    if args.json {
        write_json(&mut out, &fit)?;
        out.flush()?;
        return Ok(());
    }
    writeln!(
        out,
        "{}: R_slope {:.4e} m³/(s·Pa) (Y_rslope {:.3}), y_int {:.4e} m³/s ({:.3} L/min), R² {:.4}, RMSE {:.4} L/min over {} levels",
        log.source,
        fit.r_slope_m3_s_pa,
        fit.r_slope_m3_s_pa / R_SLOPE_MEDIAN_M3_S_PA,
        fit.y_int_m3_s,
        l_min(fit.y_int_m3_s),
        fit.r_squared,
        l_min(fit.rmse_m3_s),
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
            mpa(l.pressure_pa),
            l_min(l.flow_m3_s),
            l_min(l.residual_m3_s),
            l.temperature_k
                .map_or("–".into(), |k| format!("{:.1} °C", k - 273.15)),
            l.samples
        )?;
    }
    if let Some(t) = &fit.temperature {
        let c = |k: f64| k - CELSIUS_ZERO_K;
        writeln!(
            out,
            "normalised to {:.1} °C by the oil's viscosity ({:.1}–{:.1} °C in the log): R_slope {:.4e} m³/(s·Pa) (Y_rslope {:.3}), y_int {:.4e} m³/s ({:.3} L/min), R² {:.4}, RMSE {:.4} L/min",
            c(t.reference_temperature_k),
            c(t.temperature_range_k.0),
            c(t.temperature_range_k.1),
            t.r_slope_m3_s_pa,
            t.r_slope_m3_s_pa / R_SLOPE_MEDIAN_M3_S_PA,
            t.y_int_m3_s,
            l_min(t.y_int_m3_s),
            t.r_squared,
            l_min(t.rmse_m3_s)
        )?;
        for b in &t.bands {
            match &b.fit {
                Some(f) => writeln!(
                    out,
                    "  {:.0}–{:.0} °C, {} levels (mean {:.1} °C): as measured R_slope {:.4e} m³/(s·Pa), R² {:.4}; normalised {:.4e} m³/(s·Pa) (Y_rslope {:.3}), R² {:.4}",
                    c(b.lower_k),
                    c(b.upper_k),
                    b.levels.len(),
                    c(b.mean_temperature_k),
                    f.r_slope_m3_s_pa,
                    f.r_squared,
                    f.normalised_r_slope_m3_s_pa,
                    f.normalised_r_slope_m3_s_pa / R_SLOPE_MEDIAN_M3_S_PA,
                    f.normalised_r_squared
                )?,
                None => writeln!(
                    out,
                    "  {:.0}–{:.0} °C, {} levels: too few or too close in pressure for a line of their own",
                    c(b.lower_k),
                    c(b.upper_k),
                    b.levels.len()
                )?,
            }
        }
    }
    for w in &fit.warnings {
        writeln!(out, "warning: {w}")?;
    }
    out.flush()?;
    Ok(())
}

fn mpa(pa: f64) -> f64 {
    pa / 1e6
}

fn l_min(m3_s: f64) -> f64 {
    m3_s * 60_000.0
}

/// The fit's error for a person: pressures in MPa (and psi, the unit of the thesis's levels),
/// flows in L/min. The core states them in whole Pa and m³/s; other errors read as the core's.
fn describe(err: &LeakageError) -> String {
    let psi = |pa: f64| pa / PSI_PA;
    match *err {
        LeakageError::TooFewLevels {
            found,
            needed,
            min_plateau_s,
            tolerance_pa,
            min_pressure_pa,
        } => format!(
            "{found} pressure levels found; the fit needs at least {needed} (steady for {min_plateau_s} s \
             within {:.3} MPa ({:.0} psi), above {:.3} MPa)",
            mpa(tolerance_pa),
            psi(tolerance_pa),
            mpa(min_pressure_pa)
        ),
        LeakageError::NoPressureSpread {
            min_pa,
            max_pa,
            needed_pa,
        } => format!(
            "the levels span {:.3} to {:.3} MPa; the fit needs a spread of at least {:.3} MPa",
            mpa(min_pa),
            mpa(max_pa),
            mpa(needed_pa)
        ),
        LeakageError::NonPositiveFlow {
            level,
            pressure_pa,
            flow_m3_s,
        } => format!(
            "level {level} (at {:.3} MPa, {:.0} psi) has a case-drain flow of {:.3} L/min; \
             expected a positive flow",
            mpa(pressure_pa),
            psi(pressure_pa),
            l_min(flow_m3_s)
        ),
        _ => err.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressures_read_in_mpa_and_psi_and_flows_in_l_min() {
        let flow = describe(&LeakageError::NonPositiveFlow {
            level: 2,
            pressure_pa: 1500.0 * PSI_PA,
            flow_m3_s: -1e-6,
        });
        assert_eq!(
            flow,
            "level 2 (at 10.342 MPa, 1500 psi) has a case-drain flow of -0.060 L/min; expected a positive flow"
        );
        let levels = describe(&LeakageError::TooFewLevels {
            found: 2,
            needed: 3,
            min_plateau_s: 3.0,
            tolerance_pa: 50.0 * PSI_PA,
            min_pressure_pa: 0.0,
        });
        assert_eq!(
            levels,
            "2 pressure levels found; the fit needs at least 3 (steady for 3 s within 0.345 MPa (50 psi), above 0.000 MPa)"
        );
        let spread = describe(&LeakageError::NoPressureSpread {
            min_pa: 10.0e6,
            max_pa: 10.05e6,
            needed_pa: 1e5,
        });
        assert_eq!(
            spread,
            "the levels span 10.000 to 10.050 MPa; the fit needs a spread of at least 0.100 MPa"
        );
    }

    #[test]
    fn other_errors_read_as_the_core_words_them() {
        let err = LeakageError::NotFinite;
        assert_eq!(describe(&err), err.to_string());
    }
}
