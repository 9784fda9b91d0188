//! What the service does below the HTTP layer: store a step test, an estimator, a leakage test,
//! and read an uploaded log. Routes, jobs and the demo fleet all call these, so nothing that
//! stores a test or an estimator depends on an HTTP handler. They take the application state
//! (or a transaction) and answer the crate's one error, `ApiError`.

pub mod estimators;
pub mod leakage_tests;
pub mod logs;
pub mod step_tests;
