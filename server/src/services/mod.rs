//! What the service does below the HTTP layer: store a step test (queueing its assessment) or a
//! leakage test, and read an uploaded log. Routes and the demo fleet call these, so nothing that
//! stores a test depends on an HTTP handler. They take the application state (or a
//! transaction) and answer the crate's one error, `ApiError`. They sit above `jobs` (an upload
//! queues its assessment); what a job stores itself is below both (an estimator:
//! `pipeline::store_estimator`, which [`estimators`] re-exports).

pub mod estimators;
pub mod leakage_tests;
pub mod logs;
pub mod step_tests;
