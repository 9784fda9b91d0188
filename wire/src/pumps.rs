//! `/api/pumps` and `/api/pump-types`: pumps by serial number, their data and history, and the
//! types they belong to.

use pumpwatch_core::{
    assessment::OilReference,
    fleet::Trend,
    oil::{CELSIUS_ZERO_K, IsoVg, MM2_S, Oil},
    params::PumpParams,
};
use serde::{Deserialize, Serialize};

use crate::fleet::{LimitsView, PumpSummary};

/// A pump type as the API shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PumpType {
    pub id: i64,
    pub name: String,
    /// The parameter set (`PumpParams`, SI units).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub params: PumpParams,
    /// Number of pistons (from the parameters).
    pub pistons: u32,
    /// Rated shaft speed, rev/min (from the parameters).
    pub rated_speed_rpm: f64,
    /// Default limits of its pumps.
    pub limits: LimitsView,
    pub active_estimator_id: Option<i64>,
    pub created_at: String,
    /// Its oil, as given; absent when unknown (leakage is then reported as measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oil: Option<OilSpec>,
    /// The oil's viscosity line (ASTM D341) that `oil` gives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oil_viscosity: Option<OilViscosity>,
}

/// A pump type's oil: an ISO VG grade with its viscosity index, or the datasheet's kinematic
/// viscosities at 40 and 100 °C; and the oil temperature its pumps' leakage is normalised to.
///
/// Laminar leakage scales with 1/ν, so with an oil every test whose oil temperature is known
/// (a temperature channel in the log, else the test's `oil_temperature_c`) is also reported at
/// the reference temperature, and that value is the one classed and trended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct OilSpec {
    /// ISO 3448 grade: 46 for ISO VG 46 (with `viscosity_index`; not with the viscosities).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iso_vg: Option<u32>,
    /// Viscosity index of the grade (ASTM D2270), – (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_index: Option<f64>,
    /// Kinematic viscosity at 40 °C, mm²/s (with `nu100_mm2_s`, instead of a grade).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nu40_mm2_s: Option<f64>,
    /// Kinematic viscosity at 100 °C, mm²/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nu100_mm2_s: Option<f64>,
    /// The temperature leakage is normalised to, °C (default 50).
    #[serde(default = "default_reference_temperature_c")]
    pub reference_temperature_c: f64,
}

fn default_reference_temperature_c() -> f64 {
    50.0
}

/// What an [`OilSpec`] gives: the viscosity line through 40 and 100 °C.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct OilViscosity {
    /// At 40 °C, mm²/s.
    pub nu40_mm2_s: f64,
    /// At 100 °C, mm²/s.
    pub nu100_mm2_s: f64,
    /// At the reference temperature, mm²/s.
    pub nu_reference_mm2_s: f64,
    /// Viscosity index (ASTM D2270), –, when defined.
    pub viscosity_index: Option<f64>,
}

impl OilSpec {
    /// An ISO VG grade of viscosity index `viscosity_index`, normalised to
    /// `reference_temperature_c` (°C).
    pub fn grade(iso_vg: u32, viscosity_index: f64, reference_temperature_c: f64) -> Self {
        Self {
            iso_vg: Some(iso_vg),
            viscosity_index: Some(viscosity_index),
            nu40_mm2_s: None,
            nu100_mm2_s: None,
            reference_temperature_c,
        }
    }

    /// The core's oil and reference temperature; the error names the field at fault.
    pub fn reference(&self) -> Result<OilReference, (&'static str, String)> {
        let oil = match (self.iso_vg, self.nu40_mm2_s, self.nu100_mm2_s) {
            (Some(n), None, None) => {
                let grade = IsoVg::try_from(n).map_err(|e| ("iso_vg", e))?;
                let vi = self.viscosity_index.unwrap_or(100.0);
                Oil::from_iso_vg(grade, vi).map_err(|e| ("viscosity_index", e.to_string()))?
            }
            (None, Some(nu40), Some(nu100)) => {
                if self.viscosity_index.is_some() {
                    return Err((
                        "viscosity_index",
                        "goes with iso_vg; the viscosities give it already".into(),
                    ));
                }
                Oil::from_datasheet_mm2_s(nu40, nu100).map_err(|e| ("nu40_mm2_s", e.to_string()))?
            }
            (Some(_), _, _) => {
                return Err((
                    "iso_vg",
                    "give a grade or the two viscosities, not both".into(),
                ));
            }
            (None, None, None) => {
                return Err((
                    "iso_vg",
                    "give a grade (iso_vg, with viscosity_index) or nu40_mm2_s and nu100_mm2_s"
                        .into(),
                ));
            }
            (None, None, Some(_)) => {
                return Err(("nu40_mm2_s", "needed with nu100_mm2_s".into()));
            }
            (None, Some(_), None) => {
                return Err(("nu100_mm2_s", "needed with nu40_mm2_s".into()));
            }
        };
        let t_c = self.reference_temperature_c;
        if !(t_c.is_finite() && (-50.0..=150.0).contains(&t_c)) {
            return Err((
                "reference_temperature_c",
                format!("must be an oil temperature from −50 to 150 °C (got {t_c})"),
            ));
        }
        Ok(OilReference {
            oil,
            reference_temperature_k: t_c + CELSIUS_ZERO_K,
        })
    }
}

impl OilViscosity {
    /// The line of `reference`.
    pub fn of(reference: &OilReference) -> Self {
        let mm2_s = |t_c: f64| reference.oil.kinematic_viscosity_m2_s(t_c + CELSIUS_ZERO_K) / MM2_S;
        let (nu40, nu100) = (mm2_s(40.0), mm2_s(100.0));
        Self {
            nu40_mm2_s: nu40,
            nu100_mm2_s: nu100,
            nu_reference_mm2_s: reference
                .oil
                .kinematic_viscosity_m2_s(reference.reference_temperature_k)
                / MM2_S,
            viscosity_index: reference.oil.viscosity_index().ok(),
        }
    }
}

/// Body of `POST /api/pump-types/{id}/activate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ActivateRequest {
    pub estimator_id: i64,
    /// Also queue a job that assesses every test of the type with it (old assessments are kept).
    #[serde(default)]
    pub reassess: bool,
}

/// The answer to an activation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Activated {
    pub pump_type: PumpType,
    /// The re-assessment job, when asked for.
    pub reassess_job_id: Option<i64>,
}

/// A page of pumps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PumpPage {
    pub pumps: Vec<PumpSummary>,
    /// How many pass the filters.
    pub total: usize,
    pub page: usize,
    pub per_page: usize,
}

/// A pump's data, as given when registering or changing it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PumpBody {
    pub serial: String,
    pub pump_type_id: i64,
    pub site: String,
    /// Machine or place in the plant.
    #[serde(default)]
    pub location: String,
    /// A date, 2024-05-01.
    #[serde(default)]
    pub installed_on: Option<String>,
    /// The pump's own limits (default: its type's).
    #[serde(default)]
    pub limits: Option<LimitsView>,
    #[serde(default)]
    pub notes: String,
}

/// Changes to a pump: only the members given change (`limits: null` returns to the type's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PumpChange {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub serial: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pump_type_id: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub location: Option<String>,
    #[serde(
        default,
        with = "double_option",
        skip_serializing_if = "Option::is_none"
    )]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<String>))]
    pub installed_on: Option<Option<String>>,
    #[serde(
        default,
        with = "double_option",
        skip_serializing_if = "Option::is_none"
    )]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<LimitsView>))]
    pub limits: Option<Option<LimitsView>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
}

/// `null` (Some(None)) told apart from a missing member (None).
mod double_option {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn deserialize<'de, T, D>(d: D) -> Result<Option<Option<T>>, D::Error>
    where
        T: Deserialize<'de>,
        D: Deserializer<'de>,
    {
        Option::<T>::deserialize(d).map(Some)
    }

    pub fn serialize<T: Serialize, S: Serializer>(
        v: &Option<Option<T>>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match v {
            Some(inner) => inner.serialize(s),
            None => s.serialize_none(),
        }
    }
}

/// A pump's full record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Pump {
    #[serde(flatten)]
    pub summary: PumpSummary,
    pub notes: String,
    pub created_at: String,
    pub updated_at: String,
}

/// One point of a pump's estimate history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct HistoryEstimate {
    pub test_id: i64,
    pub tested_at: String,
    pub oil_temperature_c: Option<f64>,
    pub assessment_id: i64,
    pub estimator_id: i64,
    /// Y_rslope, –, and its interval.
    pub leakage_factor: f64,
    pub leakage_lower: f64,
    pub leakage_upper: f64,
    pub r_slope_m3_s_pa: f64,
    /// Case-drain flow at the pump's reference pressure, m³/s, and at the interval's ends.
    pub case_drain_ref_m3_s: f64,
    pub case_drain_ref_lower_m3_s: f64,
    pub case_drain_ref_upper_m3_s: f64,
}

/// A measured (steady-state) leakage test in the history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct HistoryLeakageTest {
    pub leakage_test_id: i64,
    pub tested_at: String,
    pub oil_temperature_c: Option<f64>,
    pub r_slope_m3_s_pa: f64,
    pub y_int_m3_s: f64,
    pub r_squared: f64,
    /// The fitted line at the pump's reference pressure, m³/s.
    pub case_drain_ref_m3_s: f64,
}

/// Body of `GET /api/pumps/{id}/history`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct History {
    pub pump: PumpSummary,
    /// Per test its newest estimate, oldest test first.
    pub estimates: Vec<HistoryEstimate>,
    pub leakage_tests: Vec<HistoryLeakageTest>,
    /// The Theil–Sen line through the estimates' case-drain flows (flow = intercept + slope·t,
    /// t in Unix seconds).
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub trend: Option<Trend>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_change_sends_only_what_changes_and_null_for_a_cleared_member() {
        let change = PumpChange {
            site: Some("Gdańsk".into()),
            limits: Some(None),
            ..PumpChange::default()
        };
        let json = serde_json::to_value(&change).unwrap();
        assert_eq!(json, serde_json::json!({"site": "Gdańsk", "limits": null}));
        let back: PumpChange = serde_json::from_value(json).unwrap();
        assert_eq!(back, change);
    }
}
