//! `pumpwatch`: the service (`serve`) and the model's command line.

use clap::{Parser, Subcommand};
use pumpwatch_server::{commands, config::ServeArgs, startup, telemetry};

#[derive(Debug, Parser)]
#[command(
    name = "pumpwatch",
    version,
    about = "PumpWatch: leakage monitoring for load-sensing piston pumps"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the HTTP service: API, dashboard and the SQLite store.
    Serve(ServeArgs),
    #[command(flatten)]
    Model(commands::ModelCommand),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Serve(args) => {
            telemetry::init("info,sqlx=warn,diffsol=warn");
            tokio::runtime::Runtime::new()?.block_on(startup::serve(args))
        }
        Command::Model(command) => commands::run(command),
    }
}
