//! PumpWatch's service: the HTTP API, the SQLite store and the command line around `pumpwatch-core`.
//!
//! `pumpwatch serve` goes through [`startup::serve`]; the model subcommands live in [`commands`].

pub mod commands;
pub mod config;
pub mod db;
pub mod error;
pub mod routes;
pub mod startup;
pub mod state;
pub mod telemetry;
