//! The model's command line: `simulate`, `steady`, `dataset`, `train`, `reproduce`, `bench`.
//!
//! Each subcommand is a thin shell over `pumpwatch-core`: parse arguments, call the core, print.

mod bench;
mod dataset;
mod dataset_file;
mod params_file;
mod reproduce;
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
    /// Time the computations (medians over repeated runs).
    Bench(bench::BenchArgs),
}

/// Run one model subcommand, printing to stdout.
pub fn run(command: ModelCommand) -> anyhow::Result<()> {
    match command {
        ModelCommand::Simulate(args) => simulate::run(args),
        ModelCommand::Steady(args) => steady::run(args),
        ModelCommand::Reproduce(args) => reproduce::run(args),
        ModelCommand::Dataset(args) => dataset::run(args),
        ModelCommand::Train(args) => train::run(args),
        ModelCommand::Bench(args) => bench::run(args),
    }
}
