//! A test-level interval calibrated on labelled logs: how a test's estimate errs on logs whose
//! leakage is known, and the split-conformal half-width that follows.

use crate::estimator::conformal_half_width;
use serde::{Deserialize, Serialize};

/// How a test's estimate (the median over its steps) errs on labelled logs, and the
/// split-conformal half-width that follows. The interval from cross-validation covers the
/// simulated training noise only; a real rig adds model mismatch (a bias shared by all steps of
/// one pump), so the interval of a test is calibrated on logs whose leakage is known.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogCalibration {
    /// Half-width of the test's interval at `level`, target units.
    pub half_width: f64,
    /// Nominal coverage, 0–1.
    pub level: f64,
    /// Labelled logs used.
    pub logs: usize,
    /// Mean error (estimate − truth) on them, reported, not corrected.
    pub bias: f64,
    /// RMSE on them.
    pub rmse: f64,
    /// What the logs were (e.g. "40 rig logs, mismatch typical, seeds 20000–20039").
    pub description: String,
}

/// A test-level calibration cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The level is not a coverage.
    #[error("the calibration level {level} is not a coverage in (0, 1)")]
    Level { level: f64 },
    /// Too few labelled tests for the level.
    #[error(
        "{got} labelled tests cannot calibrate a {:.0} % interval: split-conformal needs at least {needed}",
        .level * 100.0
    )]
    TooFewTests {
        got: usize,
        needed: usize,
        level: f64,
    },
    /// An error is NaN or infinite.
    #[error("the error of labelled test {index} is {value}, not a finite number")]
    NonFinite { index: usize, value: f64 },
}

impl LogCalibration {
    /// The fewest labelled tests that calibrate a `level` interval: ⌈level / (1 − level)⌉, so
    /// that the conformal rank ⌈(n + 1)·level⌉ is one of the n errors (9 at 0.9).
    pub fn min_tests(level: f64) -> Result<usize, CalibrationError> {
        if !(level > 0.0 && level < 1.0) {
            return Err(CalibrationError::Level { level });
        }
        // The small allowance keeps 0.9 / 0.1 = 9.000000000000002 at 9.
        Ok(((level / (1.0 - level)) - 1e-9).ceil().max(1.0) as usize)
    }

    /// From the errors (estimate − truth) of labelled tests.
    pub fn from_errors(
        errors: &[f64],
        level: f64,
        description: String,
    ) -> Result<Self, CalibrationError> {
        let needed = Self::min_tests(level)?;
        if errors.len() < needed {
            return Err(CalibrationError::TooFewTests {
                got: errors.len(),
                needed,
                level,
            });
        }
        if let Some((index, &value)) = errors.iter().enumerate().find(|(_, e)| !e.is_finite()) {
            return Err(CalibrationError::NonFinite { index, value });
        }
        let n = errors.len() as f64;
        let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
        Ok(Self {
            half_width: conformal_half_width(&mut abs, level),
            level,
            logs: errors.len(),
            bias: errors.iter().sum::<f64>() / n,
            rmse: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            description,
        })
    }
}
