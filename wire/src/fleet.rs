//! `/api/fleet` and the pump summary every list shows.

use std::collections::BTreeMap;

use pumpwatch_core::{
    assessment::ServiceLimit,
    fleet::{HealthLimits, Trend},
};
use serde::{Deserialize, Serialize};

/// Case-drain limits at a reference pressure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct LimitsView {
    /// Pa.
    pub reference_pressure_pa: f64,
    /// Case-drain flow at the reference pressure where a pump gets a warning, m³/s.
    pub warning_m3_s: f64,
    /// Case-drain flow at the reference pressure beyond which a pump is due, m³/s.
    pub limit_m3_s: f64,
}

impl LimitsView {
    pub fn to_core(self) -> HealthLimits {
        HealthLimits {
            reference_pressure_pa: self.reference_pressure_pa,
            warning_m3_s: self.warning_m3_s,
            limit_m3_s: self.limit_m3_s,
        }
    }
}

impl Default for LimitsView {
    /// The core's default service limit (10.44 L/min at 19.31 MPa = 2800 psi), warning at 90 %.
    fn default() -> Self {
        let limit = ServiceLimit::default();
        Self {
            reference_pressure_pa: limit.reference_pressure_pa,
            warning_m3_s: limit.case_drain_limit_m3_s * (1.0 - limit.band),
            limit_m3_s: limit.case_drain_limit_m3_s,
        }
    }
}

/// One pump of the fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PumpSummary {
    pub id: i64,
    pub serial: String,
    pub pump_type_id: i64,
    pub pump_type: String,
    pub site: String,
    pub location: String,
    pub installed_on: Option<String>,
    pub archived_at: Option<String>,
    /// The limits that hold for this pump (its own, else its type's).
    pub limits: LimitsView,
    /// Whether the pump has limits of its own.
    pub limit_overridden: bool,
    /// `below`, `warning`, `beyond` (the latest estimate against the limits), or `no_data`.
    pub status: String,
    /// Tests with an estimate.
    pub observations: i64,
    pub latest_test_id: Option<i64>,
    pub latest_tested_at: Option<String>,
    /// The latest estimate of the leakage factor Y_rslope, –, and its interval.
    pub leakage_factor: Option<f64>,
    pub leakage_lower: Option<f64>,
    pub leakage_upper: Option<f64>,
    /// Case-drain flow at the reference pressure by the latest estimate, m³/s.
    pub case_drain_ref_m3_s: Option<f64>,
    /// Theil–Sen trend of that flow over the tests (slope in m³/s per second), with its
    /// confidence interval; absent below three tests.
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub trend: Option<Trend>,
    /// When the trend line reaches the limit (none when it does not rise, or the pump is beyond).
    pub projected_limit_at: Option<String>,
    /// When it reaches the warning level.
    pub projected_warning_at: Option<String>,
}

/// Pumps per status.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StatusCounts {
    pub total: usize,
    pub below: usize,
    pub warning: usize,
    pub beyond: usize,
    pub no_data: usize,
}

impl StatusCounts {
    /// Count one pump of `status`.
    pub fn add(&mut self, status: &str) {
        self.total += 1;
        match status {
            "below" => self.below += 1,
            "warning" => self.warning += 1,
            "beyond" => self.beyond += 1,
            _ => self.no_data += 1,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FleetCounts {
    pub all: StatusCounts,
    pub by_site: BTreeMap<String, StatusCounts>,
    pub by_type: BTreeMap<String, StatusCounts>,
}

/// Body of `GET /api/fleet`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Fleet {
    /// The pumps that pass the filters (this page of them).
    pub pumps: Vec<PumpSummary>,
    /// How many pass the filters.
    pub total: usize,
    /// Counts over the whole fleet (filters not applied).
    pub counts: FleetCounts,
}
