//! `step_tests`: uploaded step-test logs (the bytes live in `blobs`).

use super::{Conn, Db};

#[derive(Debug, Clone)]
pub struct StepTestRow {
    pub id: i64,
    pub pump_id: i64,
    pub blob_sha256: String,
    pub file_name: String,
    pub tested_at: String,
    pub operator: String,
    pub oil_temperature_c: Option<f64>,
    pub speed_rpm: Option<f64>,
    pub read_options_json: String,
    pub summary_json: String,
    pub uploaded_by: Option<i64>,
    pub created_at: String,
}

#[derive(Debug)]
pub struct NewStepTest<'a> {
    pub pump_id: i64,
    pub blob_sha256: &'a str,
    /// The 1-based block of a file of several, 0 for a file of one.
    pub block: i64,
    pub file_name: &'a str,
    pub tested_at: &'a str,
    pub operator: &'a str,
    pub oil_temperature_c: Option<f64>,
    pub speed_rpm: Option<f64>,
    pub read_options_json: &'a str,
    pub summary_json: &'a str,
    pub uploaded_by: Option<i64>,
}

/// `Ok(None)` when this pump already has a test of this block of these bytes.
pub async fn insert(
    db: impl Into<Conn<'_>>,
    t: &NewStepTest<'_>,
) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO step_tests (pump_id, blob_sha256, block, file_name, tested_at, operator,
               oil_temperature_c, speed_rpm, read_options_json, summary_json, uploaded_by)
           VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)
           ON CONFLICT (pump_id, blob_sha256, block) DO NOTHING RETURNING id AS "id!""#,
        t.pump_id,
        t.blob_sha256,
        t.block,
        t.file_name,
        t.tested_at,
        t.operator,
        t.oil_temperature_c,
        t.speed_rpm,
        t.read_options_json,
        t.summary_json,
        t.uploaded_by
    )
    .fetch_optional(c)
    .await)
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<StepTestRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        StepTestRow,
        "SELECT id, pump_id, blob_sha256, file_name, tested_at, operator, oil_temperature_c,
                speed_rpm, read_options_json, summary_json, uploaded_by, created_at
         FROM step_tests WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await)
}

pub async fn find_by_blob(
    db: impl Into<Conn<'_>>,
    pump_id: i64,
    sha256: &str,
    block: i64,
) -> Result<Option<StepTestRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        StepTestRow,
        "SELECT id, pump_id, blob_sha256, file_name, tested_at, operator, oil_temperature_c,
                speed_rpm, read_options_json, summary_json, uploaded_by, created_at
         FROM step_tests WHERE pump_id = $1 AND blob_sha256 = $2 AND block = $3",
        pump_id,
        sha256,
        block
    )
    .fetch_optional(c)
    .await)
}

/// A pump's tests, oldest first.
pub async fn list_for_pump(db: &Db, pump_id: i64) -> Result<Vec<StepTestRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        StepTestRow,
        "SELECT id, pump_id, blob_sha256, file_name, tested_at, operator, oil_temperature_c,
                speed_rpm, read_options_json, summary_json, uploaded_by, created_at
         FROM step_tests WHERE pump_id = $1 ORDER BY tested_at, id",
        pump_id
    )
    .fetch_all(c)
    .await)
}

/// A test and its pump.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TestOfPump {
    pub id: i64,
    pub pump_id: i64,
}

/// Every test of a pump type's pumps, a pump's tests together (by pump, then by id).
pub async fn of_type_by_pump(db: &Db, pump_type_id: i64) -> Result<Vec<TestOfPump>, sqlx::Error> {
    both!(db, |c| query_as!(
        TestOfPump,
        "SELECT s.id, s.pump_id FROM step_tests s JOIN pumps p ON p.id = s.pump_id
         WHERE p.pump_type_id = $1 ORDER BY s.pump_id, s.id",
        pump_type_id
    )
    .fetch_all(c)
    .await)
}
