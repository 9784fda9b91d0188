//! One page per file, one route each (see `app.rs`).

pub mod alerts;
pub mod analysis;
pub mod estimators;
pub mod fleet;
pub mod job;
pub mod jobs;
pub mod login;
pub mod pump;
pub mod simulate;
pub mod step_test;
pub mod upload;
pub mod users;
