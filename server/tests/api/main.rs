//! The server over real HTTP on a real SQLite file, and the `pumpwatch` binary's command line:
//! one test binary, one module per resource (`cli` for the command line).

mod cli;
mod health;
mod helpers;
mod simulate;
mod static_files;
