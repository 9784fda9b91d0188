//! `leakage_tests`: steady-state leakage tests, the measured leakage line of a pump.

use super::{Conn, Db};

#[derive(Debug, Clone)]
pub struct LeakageTestRow {
    pub id: i64,
    pub pump_id: i64,
    pub blob_sha256: String,
    pub file_name: String,
    pub tested_at: String,
    pub oil_temperature_c: Option<f64>,
    pub r_slope_m3_s_pa: f64,
    pub y_int_m3_s: f64,
    pub r_squared: f64,
    pub case_drain_ref_m3_s: f64,
    pub fit_json: String,
    pub uploaded_by: Option<i64>,
    pub created_at: String,
}

#[derive(Debug)]
pub struct NewLeakageTest<'a> {
    pub pump_id: i64,
    pub blob_sha256: &'a str,
    pub file_name: &'a str,
    pub tested_at: &'a str,
    pub oil_temperature_c: Option<f64>,
    pub r_slope_m3_s_pa: f64,
    pub y_int_m3_s: f64,
    pub r_squared: f64,
    pub case_drain_ref_m3_s: f64,
    pub fit_json: &'a str,
    pub uploaded_by: Option<i64>,
}

/// `Ok(None)` when this pump already has a leakage test with these bytes.
pub async fn insert(
    db: impl Into<Conn<'_>>,
    t: &NewLeakageTest<'_>,
) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO leakage_tests (pump_id, blob_sha256, file_name, tested_at,
               oil_temperature_c, r_slope_m3_s_pa, y_int_m3_s, r_squared, case_drain_ref_m3_s,
               fit_json, uploaded_by)
           VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)
           ON CONFLICT (pump_id, blob_sha256) DO NOTHING RETURNING id AS "id!""#,
        t.pump_id,
        t.blob_sha256,
        t.file_name,
        t.tested_at,
        t.oil_temperature_c,
        t.r_slope_m3_s_pa,
        t.y_int_m3_s,
        t.r_squared,
        t.case_drain_ref_m3_s,
        t.fit_json,
        t.uploaded_by
    )
    .fetch_optional(c)
    .await)
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<LeakageTestRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        LeakageTestRow,
        "SELECT id, pump_id, blob_sha256, file_name, tested_at, oil_temperature_c,
                r_slope_m3_s_pa, y_int_m3_s, r_squared, case_drain_ref_m3_s, fit_json,
                uploaded_by, created_at
         FROM leakage_tests WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await)
}

pub async fn find_by_blob(
    db: impl Into<Conn<'_>>,
    pump_id: i64,
    sha256: &str,
) -> Result<Option<LeakageTestRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        LeakageTestRow,
        "SELECT id, pump_id, blob_sha256, file_name, tested_at, oil_temperature_c,
                r_slope_m3_s_pa, y_int_m3_s, r_squared, case_drain_ref_m3_s, fit_json,
                uploaded_by, created_at
         FROM leakage_tests WHERE pump_id = $1 AND blob_sha256 = $2",
        pump_id,
        sha256
    )
    .fetch_optional(c)
    .await)
}

pub async fn list_for_pump(db: &Db, pump_id: i64) -> Result<Vec<LeakageTestRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        LeakageTestRow,
        "SELECT id, pump_id, blob_sha256, file_name, tested_at, oil_temperature_c,
                r_slope_m3_s_pa, y_int_m3_s, r_squared, case_drain_ref_m3_s, fit_json,
                uploaded_by, created_at
         FROM leakage_tests WHERE pump_id = $1 ORDER BY tested_at, id",
        pump_id
    )
    .fetch_all(c)
    .await)
}
