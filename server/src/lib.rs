//! PumpWatch's service: the HTTP API, the SQLite and PostgreSQL stores and the job queue around
//! `pumpwatch-core`, and the `pumpwatch` binary.
//!
//! `pumpwatch serve` goes through [`startup::serve`]; the model subcommands live in the
//! `pumpwatch-cli` crate, which the binary takes as they are.
//!
//! | module | room |
//! |---|---|
//! | [`routes`] | one module per resource, the router, the access matrix, OpenAPI |
//! | [`auth`] | passwords, sessions, tokens, the role extractors, the login limit |
//! | [`db`] | one module of named queries per table |
//! | [`jobs`] | one module per job kind behind one trait, and the workers |
//! | [`services`] | what routes and the demo share: storing tests and leakage tests |
//! | [`pipeline`] | stored rows to the core's inputs: parameters, limits, estimators, logs |
//! | [`fleet`] | keeping each pump's health current |
//! | [`queue`] | the jobs only the server queues (parts, deliveries) and their insert |
//! | [`demo`] | the demo fleet of `serve --demo` |
//! | [`domain`] | values parsed at the edge: roles, serials, instants |

pub mod alerts;
pub mod auth;
pub mod config;
pub mod db;
pub mod demo;
pub mod domain;
pub mod error;
pub mod fleet;
pub mod jobs;
pub mod pipeline;
pub mod queue;
pub mod routes;
pub mod services;
pub mod startup;
pub mod state;
pub mod telemetry;
