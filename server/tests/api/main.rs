//! The server over real HTTP on a real store (a SQLite file, or PostgreSQL: `helpers`), and the
//! `pumpwatch` binary's processes and command line: one test binary, one module per resource
//! (`cli` for the command line).

mod access;
mod alerts;
mod alerts_more;
mod alerts_tls;
mod bench_profiles;
mod cli;
mod contract;
mod crash;
mod demo;
mod fleet_gzip;
mod fleet_of_processes;
mod fleet_pages;
mod flow;
mod health;
mod helpers;
mod jobs;
mod migrate_store;
mod oil;
mod process;
mod readme;
mod reassess;
mod rejections;
mod simulate;
mod sinks;
mod static_files;
mod training;
mod view_cache;
