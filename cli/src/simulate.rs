//! `pumpwatch simulate`: one step-test transient as CSV or JSON.

use super::flags::{self, positive};
use super::output::{self, write_json};
use super::params_file::ModelArgs;
use clap::{Args, ValueEnum};
use pumpwatch_core::scenario::{SimulationError, StepTest, Transient, simulate};
use pumpwatch_core::solve::Method;
use std::io::Write;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Format {
    Csv,
    Json,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// End of the window, s (the step is at 0.05 s).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.4,
        allow_negative_numbers = true,
        value_parser = positive("s")
    )]
    pub t_end: f64,
    /// Uniform output points over [0, t_end].
    #[arg(long, value_name = "N", default_value_t = 300)]
    pub points: usize,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Integration method.
    #[arg(long, value_name = METHODS, default_value = "rodas4")]
    pub method: Method,
    /// Relative tolerance of the integrator.
    #[arg(
        long,
        default_value_t = 1e-6,
        allow_negative_numbers = true,
        value_parser = positive(RTOL)
    )]
    pub rtol: f64,
}

/// The names of `Method::ALL`, for the help.
const METHODS: &str = "bdf|tr-bdf2|esdirk34|radau5|rodas4";

/// What `--rtol` takes, for its error.
pub const RTOL: &str = "a relative tolerance, e.g. 1e-6";

/// The step test's fields that come from flags (the absolute tolerance scales with `--rtol`).
const FLAGS: &[(&str, &str)] = &[
    ("t_end_s", "--t-end"),
    ("points", "--points"),
    ("solver.rtol", "--rtol"),
    ("solver.atol_relative_to_scale", "--rtol"),
];

/// A scenario the core rejects, worded by the flag that set the field when one did (`flags`:
/// pairs of field and flag).
pub fn scenario_error(flags: &[(&str, &str)], err: SimulationError) -> anyhow::Error {
    match &err {
        SimulationError::BadScenario { field, reason } => {
            flags::core_field(flags, field, reason).unwrap_or_else(|| err.into())
        }
        _ => err.into(),
    }
}

pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let params = args.model.params()?;
    let defaults = StepTest::default();
    let solver = defaults
        .solver
        .with_method(args.method)
        .tightened(args.rtol / defaults.solver.rtol);
    let test = StepTest {
        t_end_s: args.t_end,
        points: args.points,
        solver,
        ..defaults
    };
    let transient = simulate(&params, &test).map_err(|err| scenario_error(FLAGS, err))?;
    let mut out = output::stdout();
    match args.format {
        Format::Json => write_json(&mut out, &transient)?,
        Format::Csv => write_csv(&mut out, &transient)?,
    }
    out.flush()?;
    Ok(())
}

fn write_csv(out: &mut impl Write, transient: &Transient) -> std::io::Result<()> {
    writeln!(out, "{}", Transient::COLUMNS.join(","))?;
    for row in transient.rows() {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.10e}")).collect();
        writeln!(out, "{}", cells.join(","))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_names_every_method() {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(METHODS, names.join("|"));
    }
}
