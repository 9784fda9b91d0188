//! The model's command line (the `pumpwatch-cli` crate, built without the service or the
//! database; the `pumpwatch` binary of `pumpwatch-server` takes it whole): `simulate`, `steady`, `dataset`, `train`, `sensitivity`, `poles`,
//! `rig`, `inspect`, `predict`, `calibrate`, `leakage-fit`, `reproduce`, `bench`.
//!
//! Each subcommand is a thin shell over `pumpwatch-core`: parse arguments (numbers checked by
//! `flags`), call the core, print through `output`.

mod analysis;
mod bench;
mod calibrate;
mod calibrate_spread;
mod dataset;
mod dataset_file;
mod flags;
mod inspect;
mod leakage_fit;
mod log_args;
mod oil_args;
pub mod output;
mod params_file;
mod predict;
mod reproduce;
mod reproduce_experimental;
mod reproduce_robustness;
mod rig;
mod simulate;
mod steady;
mod train;

use clap::Subcommand;

/// Subcommands that run the pump model (flattened into `pumpwatch`'s top level).
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Print one step-test transient (CSV or JSON, SI units).
    Simulate(simulate::SimulateArgs),
    /// Print a steady state and its flow balance as JSON.
    Steady(steady::SteadyArgs),
    /// Print the thesis's numbers next to the model's and write them into docs/reproduction.md.
    Reproduce(reproduce::ReproduceArgs),
    /// Generate a Monte Carlo training set (Table 4.2 factors).
    Dataset(dataset::DatasetArgs),
    /// Train the leakage estimator on a dataset; prints the CV table as JSON.
    Train(train::TrainArgs),
    /// Relative sensitivities of response features to parameters (Tables 2.2, 2.3).
    Sensitivity(analysis::SensitivityArgs),
    /// Linearised poles at operating points as leakage and β_ps vary (Figs. 3.2–3.5).
    Poles(analysis::PolesArgs),
    /// Write a labelled step-test log from the virtual test rig (and LOG.truth.json).
    Rig(rig::RigArgs),
    /// Show what a log holds: channels, units, rate, pump frequencies, spectra peaks, steps.
    Inspect(inspect::InspectArgs),
    /// Estimate the leakage of each log's pump: per step and per test.
    Predict(predict::PredictArgs),
    /// Calibrate an estimator's test-level interval on labelled rig logs.
    Calibrate(calibrate::CalibrateArgs),
    /// Give a PCA estimator test intervals read at its type's fleet, from simulated tests.
    CalibrateSpread(calibrate_spread::CalibrateSpreadArgs),
    /// Fit the steady-state leakage line (Appendix C.1): R_slope and y_int.
    LeakageFit(leakage_fit::LeakageFitArgs),
    /// Time the computations (medians over repeated runs).
    Bench(bench::BenchArgs),
}

/// Run one model subcommand, printing to stdout. A closed stdout is an `io::Error` of kind
/// `BrokenPipe` in the returned chain.
pub fn run(command: ModelCommand) -> anyhow::Result<()> {
    match command {
        ModelCommand::Simulate(args) => simulate::run(args),
        ModelCommand::Steady(args) => steady::run(args),
        ModelCommand::Reproduce(args) => reproduce::run(args),
        ModelCommand::Dataset(args) => dataset::run(args),
        ModelCommand::Train(args) => train::run(args),
        ModelCommand::Sensitivity(args) => analysis::sensitivity(args),
        ModelCommand::Poles(args) => analysis::poles(args),
        ModelCommand::Rig(args) => rig::run(args),
        ModelCommand::Inspect(args) => inspect::run(args),
        ModelCommand::Predict(args) => predict::run(args),
        ModelCommand::Calibrate(args) => calibrate::run(args),
        ModelCommand::CalibrateSpread(args) => calibrate_spread::run(args),
        ModelCommand::LeakageFit(args) => leakage_fit::run(args),
        ModelCommand::Bench(args) => bench::run(args),
    }
}
