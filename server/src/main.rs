//! `pumpwatch`: the service (`serve`) and the model's command line.

use clap::{Parser, Subcommand};
use pumpwatch_server::{commands, config::ServeArgs, startup, telemetry};
use std::process::ExitCode;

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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Serve(args) => {
            telemetry::init("info,sqlx=warn,diffsol=warn");
            tokio::runtime::Runtime::new()
                .map_err(anyhow::Error::from)
                .and_then(|runtime| runtime.block_on(startup::serve(args)))
        }
        Command::Model(command) => commands::run(command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output has gone (`pumpwatch … | head`): nothing is wrong, and no one
        // is left to tell. The usual Unix tools end quietly here too.
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            // As `main() -> anyhow::Result<()>` printed it: the message and its causes.
            eprintln!("Error: {err:?}");
            ExitCode::FAILURE
        }
    }
}

/// Did writing to a closed pipe cause `err`?
fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        let kind = cause
            .downcast_ref::<std::io::Error>()
            .map(std::io::Error::kind)
            .or_else(|| cause.downcast_ref::<serde_json::Error>()?.io_error_kind());
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context as _;
    use std::io::{Error, ErrorKind, Write};

    /// A writer whose reader has gone.
    struct ClosedPipe;

    impl Write for ClosedPipe {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(Error::from(ErrorKind::BrokenPipe))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_broken_pipe_is_recognised_through_context_and_serde_json() {
        let direct = anyhow::Error::from(Error::from(ErrorKind::BrokenPipe));
        assert!(is_broken_pipe(&direct));
        let wrapped = Err::<(), _>(Error::from(ErrorKind::BrokenPipe))
            .context("writing the table")
            .unwrap_err();
        assert!(is_broken_pipe(&wrapped));
        let json = serde_json::to_writer(ClosedPipe, &[1.0, 2.0]).unwrap_err();
        assert!(is_broken_pipe(&anyhow::Error::from(json)));
    }

    #[test]
    fn other_errors_are_not_a_broken_pipe() {
        assert!(!is_broken_pipe(&anyhow::anyhow!(
            "--rate: must be positive"
        )));
        let full = anyhow::Error::from(Error::from(ErrorKind::StorageFull));
        assert!(!is_broken_pipe(&full));
    }
}
