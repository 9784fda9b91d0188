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
    /// The snapshot of the fleet this answer comes from (pumps, `total` and `counts` alike):
    /// send it back as `snapshot` to page through the same fleet while it changes. Absent when
    /// the server could not keep one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshot: Option<String>,
    /// The `cursor` of the next page of the same snapshot, filters and sort; absent on the last
    /// page (or without a snapshot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<String>,
}

/// One pump as the summaries name it: where it stands against its limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PumpBrief {
    pub id: i64,
    pub serial: String,
    pub site: String,
    pub pump_type: String,
    /// `below`, `warning`, `beyond` or `no_data`.
    pub status: String,
    /// Case-drain flow at the reference pressure by the latest estimate, m³/s.
    pub case_drain_ref_m3_s: Option<f64>,
    /// The pump's warning level and service limit at the reference pressure, m³/s.
    pub warning_m3_s: f64,
    pub limit_m3_s: f64,
    /// `case_drain_ref_m3_s / limit_m3_s`, –.
    pub limit_fraction: Option<f64>,
    /// Which way the trend goes (`rising`, `steady`, `falling`); absent below three tests.
    #[cfg_attr(feature = "openapi", schema(value_type = Option<String>))]
    pub trend: Option<pumpwatch_core::fleet::Direction>,
    /// When the trend line reaches the limit.
    pub projected_limit_at: Option<String>,
}

/// Pumps with an estimate whose case-drain flow is in `[from, to)` as a fraction of each one's
/// own service limit, per status.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct HistogramBin {
    /// Lower end, as a fraction of the service limit, –.
    pub from: f64,
    /// Upper end (exclusive), –; absent for the last bin, which has no upper end.
    pub to: Option<f64>,
    pub below: usize,
    pub warning: usize,
    pub beyond: usize,
}

/// A site's, a type's or the whole fleet's picture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct GroupSummary {
    /// The site's or type's name (`all` for the whole fleet).
    pub name: String,
    /// The pump type's id (per-type groups only), as `pump_type_id` filters take it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pump_type_id: Option<i64>,
    pub counts: StatusCounts,
    /// The pumps nearest their limit (or furthest beyond it), worst first.
    pub worst: Vec<PumpBrief>,
    /// The case-drain flow against the limits ([`HistogramBin`]).
    pub histogram: Vec<HistogramBin>,
}

/// Body of `GET /api/fleet/summary`: the big picture of a large fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FleetSummary {
    /// The snapshot these figures come from (as in `GET /api/fleet`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshot: Option<String>,
    pub all: GroupSummary,
    /// Per site, by name.
    pub by_site: Vec<GroupSummary>,
    /// Per pump type, by name.
    pub by_type: Vec<GroupSummary>,
    /// The horizon of `next_to_limit`, s.
    pub horizon_s: f64,
    /// The pumps whose projected limit date falls within the horizon from now, soonest first
    /// (at most `next` of them).
    pub next_to_limit: Vec<PumpBrief>,
    /// How many pumps' projected limit date falls within the horizon.
    pub next_to_limit_total: usize,
}
