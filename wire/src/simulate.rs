//! `/api/simulate`: one step test of the model with scaled leakage and bulk moduli.

use pumpwatch_core::{
    params::Factors,
    scenario::{StepTest, Transient},
};
use serde::{Deserialize, Serialize};

use crate::de::object;

/// Body of `POST /api/simulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// Multiplicative factors on the model's parameters (1 = nominal); members left out are 1.
    #[serde(default, deserialize_with = "object")]
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub factors: Factors,
    /// Output grid size.
    #[serde(default = "default_points")]
    pub points: usize,
    /// End of the window, s.
    #[serde(default = "default_t_end_s")]
    pub t_end_s: f64,
}

impl SimulateRequest {
    /// The server's default grid and window for `factors`.
    pub fn new(factors: Factors) -> Self {
        Self {
            factors,
            points: default_points(),
            t_end_s: default_t_end_s(),
        }
    }
}

fn default_points() -> usize {
    StepTest::default().points
}

fn default_t_end_s() -> f64 {
    StepTest::default().t_end_s
}

/// Body of the answer to `POST /api/simulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulateResponse {
    /// Id of the recorded run.
    pub id: i64,
    #[serde(flatten)]
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub transient: Transient,
}
