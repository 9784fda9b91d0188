//! A test's interval beyond the estimator's cross-validated one: calibrated on labelled logs of
//! the type ([`logs`]), or read at how far the type's fleet is from the model ([`spread`]).

pub mod logs;
pub mod spread;

pub use logs::{CalibrationError, LogCalibration};
pub use spread::{FleetInterval, FleetSpread, SpreadCalibration, SpreadError, SpreadPoint};
