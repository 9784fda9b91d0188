//! The server over real HTTP on a real SQLite file, and the `pumpwatch` binary's command line:
//! one test binary, one module per resource (`cli` for the command line).

mod access;
mod cli;
mod crash;
mod demo;
mod flow;
mod health;
mod helpers;
mod jobs;
mod process;
mod readme;
mod rejections;
mod simulate;
mod static_files;
