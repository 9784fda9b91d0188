//! `pumpwatch`: the service (`serve`) and the model's command line.

use clap::{Parser, Subcommand};
use pumpwatch_cli as commands;
use pumpwatch_server::{
    config::{MigrateStoreArgs, ServeArgs, WorkerArgs},
    startup, telemetry,
};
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
    /// Run the HTTP service: API, dashboard, job workers and the store (SQLite or PostgreSQL).
    Serve(ServeArgs),
    /// Run job workers only, no HTTP: more of them, on other machines, share one store's queue.
    Worker(WorkerArgs),
    /// Copy a whole store (rows, files, accounts, the queue) into a new one, SQLite or
    /// PostgreSQL, and check the copy table by table (row counts and SHA-256 of the rows).
    MigrateStore(MigrateStoreArgs),
    #[command(flatten)]
    Model(commands::ModelCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Serve(args) => {
            telemetry::init("info,sqlx=warn,diffsol=warn,tower_http=warn");
            tokio::runtime::Runtime::new()
                .map_err(anyhow::Error::from)
                .and_then(|runtime| runtime.block_on(startup::serve(args)))
        }
        Command::Worker(args) => {
            telemetry::init("info,sqlx=warn,diffsol=warn");
            tokio::runtime::Runtime::new()
                .map_err(anyhow::Error::from)
                .and_then(|runtime| runtime.block_on(startup::work(args)))
        }
        Command::MigrateStore(args) => {
            telemetry::init("warn");
            tokio::runtime::Runtime::new()
                .map_err(anyhow::Error::from)
                .and_then(|runtime| runtime.block_on(startup::migrate_store(args)))
        }
        Command::Model(command) => commands::run(command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output has gone (`pumpwatch … | head`): nothing is wrong, and no one
        // is left to tell. The usual Unix tools end quietly here too.
        Err(err) if commands::output::is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            // As `main() -> anyhow::Result<()>` printed it: the message and its causes.
            eprintln!("Error: {err:?}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{ArgAction, CommandFactory};

    /// The synopsis of a subcommand as README's command-line table writes it: required options
    /// bare, the rest in `[…]`, a repeatable one followed by `…`, a choice of one `(a|b)`, the
    /// possible values when clap knows them, else the value's name.
    fn synopsis(command: &clap::Command) -> String {
        let mut words = vec![command.get_name().to_string()];
        let subcommands: Vec<&str> = command
            .get_subcommands()
            .filter(|c| !c.is_hide_set() && c.get_name() != "help")
            .map(|c| c.get_name())
            .collect();
        if !subcommands.is_empty() {
            words.push(subcommands.join("|"));
        }
        let choice_of_one: Vec<&clap::ArgGroup> = command
            .get_groups()
            .filter(|g| g.is_required_set() && !(*g).clone().is_multiple())
            .collect();
        let mut grouped_done = Vec::new();
        for arg in command.get_arguments() {
            let id = arg.get_id().as_str();
            if id == "help" || id == "version" || arg.is_hide_set() {
                continue;
            }
            if let Some(group) = choice_of_one
                .iter()
                .find(|g| g.get_args().any(|a| a == arg.get_id()))
            {
                if !grouped_done.contains(&group.get_id()) {
                    grouped_done.push(group.get_id());
                    let members: Vec<String> = group
                        .get_args()
                        .map(|a| {
                            let member = command.get_arguments().find(|x| x.get_id() == a);
                            one_arg(member.expect("a group member"))
                        })
                        .collect();
                    words.push(format!("({})", members.join("|")));
                }
                continue;
            }
            let word = one_arg(arg);
            let repeated = matches!(arg.get_action(), ArgAction::Append);
            words.push(
                match (arg.is_required_set(), arg.is_positional(), repeated) {
                    (true, _, _) => word,
                    (false, true, _) => format!("[{word}]"),
                    (false, false, true) => format!("[{word}]…"),
                    (false, false, false) => format!("[{word}]"),
                },
            );
        }
        words.join(" ")
    }

    /// `--flag VALUE`, `--flag`, or a positional's `VALUE` (`VALUE...` when it takes several).
    fn one_arg(arg: &clap::Arg) -> String {
        let choices: Vec<String> = arg
            .get_possible_values()
            .iter()
            .filter(|v| !v.is_hide_set())
            .map(|v| v.get_name().to_string())
            .collect();
        let value = if !choices.is_empty() {
            choices.join("|")
        } else {
            arg.get_value_names()
                .map(|names| {
                    names
                        .iter()
                        .map(|n| n.to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .unwrap_or_else(|| arg.get_id().as_str().to_uppercase())
        };
        match arg.get_long() {
            None if arg.get_num_args().is_some_and(|n| n.max_values() > 1) => format!("{value}..."),
            None => value,
            Some(long) if arg.get_action().takes_values() => format!("--{long} {value}"),
            Some(long) => format!("--{long}"),
        }
    }

    #[test]
    fn readme_command_table_is_the_command_line() {
        let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md"))
            .expect("README.md");
        let section = readme
            .split("## The command line")
            .nth(1)
            .expect("README has a command-line section");
        let table = section
            .split("\n\n")
            .find(|p| p.starts_with("| command"))
            .expect("its table");
        let documented: Vec<String> = table
            .lines()
            .skip(2)
            .map(|row| {
                let cell = row.trim_start_matches("| `");
                cell[..cell.find("` |").expect("a code cell")].replace("\\|", "|")
            })
            .collect();
        let mut cli = Cli::command();
        cli.build();
        let model = cli
            .get_subcommands()
            .filter(|c| !matches!(c.get_name(), "serve" | "worker" | "migrate-store" | "help"));
        let mut expected: Vec<String> = model.map(synopsis).collect();
        // In any order (README's is by topic).
        let mut documented = documented;
        documented.sort();
        expected.sort();
        assert_eq!(
            documented,
            expected,
            "README's command-line table is behind `--help`; its first column should read:\n{}",
            expected
                .iter()
                .map(|e| format!("| `{}` |", e.replace('|', "\\|")))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
}
