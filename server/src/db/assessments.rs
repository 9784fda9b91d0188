//! `assessments`: an estimator's verdict on a test; the newest per test counts.

use super::{Conn, Db};

#[derive(Debug, Clone)]
pub struct AssessmentRow {
    pub id: i64,
    pub test_id: i64,
    pub estimator_id: i64,
    pub leakage_factor: f64,
    pub leakage_lower: f64,
    pub leakage_upper: f64,
    pub r_slope_m3_s_pa: f64,
    pub case_drain_ref_m3_s: f64,
    pub result_json: String,
    pub job_id: Option<i64>,
    pub created_at: String,
}

#[derive(Debug)]
pub struct NewAssessment<'a> {
    pub test_id: i64,
    pub estimator_id: i64,
    pub leakage_factor: f64,
    pub leakage_lower: f64,
    pub leakage_upper: f64,
    pub r_slope_m3_s_pa: f64,
    pub case_drain_ref_m3_s: f64,
    pub result_json: &'a str,
    pub job_id: Option<i64>,
    /// The test's prior distance from its type's model, when measured, –.
    pub spread_distance: Option<f64>,
}

pub async fn insert(db: impl Into<Conn<'_>>, a: &NewAssessment<'_>) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO assessments (test_id, estimator_id, leakage_factor, leakage_lower,
               leakage_upper, r_slope_m3_s_pa, case_drain_ref_m3_s, result_json, job_id,
               spread_distance)
           VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10) RETURNING id AS "id!""#,
        a.test_id,
        a.estimator_id,
        a.leakage_factor,
        a.leakage_lower,
        a.leakage_upper,
        a.r_slope_m3_s_pa,
        a.case_drain_ref_m3_s,
        a.result_json,
        a.job_id,
        a.spread_distance
    )
    .fetch_one(c)
    .await)
}

/// The prior distances of a type's pumps by one estimator: one row for each
/// test's newest assessment that measured one — what its fleet median is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetDistanceRow {
    pub test_id: i64,
    pub pump_id: i64,
    pub spread_distance: f64,
}

pub async fn fleet_distances(
    db: impl Into<Conn<'_>>,
    pump_type_id: i64,
    estimator_id: i64,
) -> Result<Vec<FleetDistanceRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        FleetDistanceRow,
        r#"SELECT s.id AS "test_id!", s.pump_id AS "pump_id!",
                  a.spread_distance AS "spread_distance!"
           FROM step_tests s
           JOIN pumps p ON p.id = s.pump_id
           JOIN assessments a ON a.id = (SELECT max(id) FROM assessments WHERE test_id = s.id)
           WHERE p.pump_type_id = $1 AND p.archived_at IS NULL AND a.estimator_id = $2
             AND a.spread_distance IS NOT NULL"#,
        pump_type_id,
        estimator_id
    )
    .fetch_all(c)
    .await)
}

/// Every assessment of a test, newest first.
pub async fn list_for_test(db: &Db, test_id: i64) -> Result<Vec<AssessmentRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        AssessmentRow,
        "SELECT id, test_id, estimator_id, leakage_factor, leakage_lower, leakage_upper,
                r_slope_m3_s_pa, case_drain_ref_m3_s, result_json, job_id, created_at
         FROM assessments WHERE test_id = $1 ORDER BY id DESC",
        test_id
    )
    .fetch_all(c)
    .await)
}

/// A pump's estimate history: per test its newest assessment (tests without one are left out),
/// oldest test first.
#[derive(Debug, Clone)]
pub struct HistoryRow {
    pub test_id: i64,
    pub tested_at: String,
    pub oil_temperature_c: Option<f64>,
    pub assessment_id: i64,
    pub estimator_id: i64,
    pub leakage_factor: f64,
    pub leakage_lower: f64,
    pub leakage_upper: f64,
    pub r_slope_m3_s_pa: f64,
    pub case_drain_ref_m3_s: f64,
}

pub async fn history(
    db: impl Into<Conn<'_>>,
    pump_id: i64,
) -> Result<Vec<HistoryRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        HistoryRow,
        r#"SELECT s.id AS "test_id!", s.tested_at, s.oil_temperature_c,
                  a.id AS "assessment_id!", a.estimator_id, a.leakage_factor, a.leakage_lower,
                  a.leakage_upper, a.r_slope_m3_s_pa, a.case_drain_ref_m3_s
           FROM step_tests s
           JOIN assessments a ON a.id = (SELECT max(id) FROM assessments WHERE test_id = s.id)
           WHERE s.pump_id = $1
           ORDER BY s.tested_at, s.id"#,
        pump_id
    )
    .fetch_all(c)
    .await)
}
