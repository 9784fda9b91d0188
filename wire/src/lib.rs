//! The bodies of PumpWatch's HTTP API, defined once: the server serialises them (and documents
//! them in its OpenAPI document, with the `openapi` feature), the browser app deserialises the
//! same types. A renamed or retyped member fails to compile on both sides, not at run time.
//!
//! Units are SI throughout (Pa, m³/s, rad, s); the browser converts at the edge. Measured
//! results (estimates, spectra, step windows) are the core's own serde types.

pub mod alerts;
pub mod auth;
pub mod de;
pub mod estimators;
pub mod fleet;
pub mod jobs;
pub mod problem;
pub mod profiles;
pub mod pumps;
pub mod simulate;
pub mod step_tests;

pub use auth::Role;
pub use problem::Problem;
