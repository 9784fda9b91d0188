//! `/api/bench-profiles`: how a bench's exports are read, stored once instead of a mapping per
//! upload. A profile is a name, the read options (the mapping by column name or index with units
//! and scales, the time column, the date order, the rate, the block), optionally the oil
//! temperature and the shaft speed the bench runs at, kept per site or pump type. Every edit is a
//! new version; the versions are kept, and a test records the profile and version it was read
//! with. The command line's `--profile FILE` takes the same JSON (a [`BenchProfile`] as the
//! service answers it, or its `profile` alone).

use pumpwatch_core::log::ReadOptions;
use serde::{Deserialize, Serialize};

/// What a profile says (the body of a create or an edit, and each version's content).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ProfileBody {
    /// Unique among profiles, 1–100 characters.
    pub name: String,
    /// The site whose bench it is, if it is kept per site.
    #[serde(default)]
    pub site: Option<String>,
    /// The pump type it is for, if it is kept per type.
    #[serde(default)]
    pub pump_type_id: Option<i64>,
    /// How to read the bench's files (core `ReadOptions`: `mapping`, `time_column`,
    /// `date_order`, `sample_rate_hz`, `block`, …); the channels required are set by the
    /// estimator at upload.
    #[serde(default, deserialize_with = "object_only")]
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub read_options: ReadOptions,
    /// The oil temperature the bench runs at, °C: a test read with the profile takes it when
    /// the upload gives none.
    #[serde(default)]
    pub oil_temperature_c: Option<f64>,
    /// The bench's shaft speed, rev/min: a test read with the profile takes it when the upload
    /// gives none.
    #[serde(default)]
    pub speed_rpm: Option<f64>,
}

/// The read options as a JSON object only (serde would also take a struct's members as a list).
fn object_only<'de, D: serde::Deserializer<'de>>(d: D) -> Result<ReadOptions, D::Error> {
    use serde::de::Error as _;
    let value = serde_json::Value::deserialize(d)?;
    if !value.is_object() {
        return Err(D::Error::custom("read_options must be an object"));
    }
    serde_json::from_value(value).map_err(D::Error::custom)
}

/// A stored profile: its newest version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct BenchProfile {
    pub id: i64,
    /// 1 when created, one more per edit.
    pub version: i64,
    /// When it was archived (it is then not offered for uploads), UTC.
    pub archived_at: Option<String>,
    pub created_at: String,
    /// When the newest version was saved, and by whom.
    pub updated_at: String,
    pub updated_by: Option<i64>,
    pub profile: ProfileBody,
}

/// One version of a profile, as it was saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ProfileVersion {
    pub version: i64,
    pub created_at: String,
    pub created_by: Option<i64>,
    pub profile: ProfileBody,
}

/// The profile and version a test was read with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ProfileUsed {
    pub id: i64,
    pub version: i64,
    pub name: String,
}
