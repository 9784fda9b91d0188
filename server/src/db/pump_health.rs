//! `pump_health`: each pump's current health (recomputed by [`crate::fleet`]), and the fleet
//! rows that join it to the pumps and their types.

use sqlx::{SqliteExecutor, SqlitePool};

#[derive(Debug, Clone, Default)]
pub struct HealthValues {
    pub observations: i64,
    pub latest_test_id: Option<i64>,
    pub latest_tested_at: Option<String>,
    pub leakage_factor: Option<f64>,
    pub leakage_lower: Option<f64>,
    pub leakage_upper: Option<f64>,
    pub case_drain_ref_m3_s: Option<f64>,
    pub status: Option<String>,
    pub trend_json: Option<String>,
    pub trend_direction: Option<String>,
    pub projected_limit_at: Option<String>,
    pub projected_warning_at: Option<String>,
}

pub async fn upsert(
    db: impl SqliteExecutor<'_>,
    pump_id: i64,
    h: &HealthValues,
    now: &str,
) -> Result<(), sqlx::Error> {
    sqlx::query!(
        "INSERT INTO pump_health (pump_id, observations, latest_test_id, latest_tested_at,
             leakage_factor, leakage_lower, leakage_upper, case_drain_ref_m3_s, status, trend_json,
             trend_direction, projected_limit_at, projected_warning_at, updated_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)
         ON CONFLICT (pump_id) DO UPDATE SET observations = excluded.observations,
             latest_test_id = excluded.latest_test_id, latest_tested_at = excluded.latest_tested_at,
             leakage_factor = excluded.leakage_factor, leakage_lower = excluded.leakage_lower,
             leakage_upper = excluded.leakage_upper,
             case_drain_ref_m3_s = excluded.case_drain_ref_m3_s, status = excluded.status,
             trend_json = excluded.trend_json, trend_direction = excluded.trend_direction,
             projected_limit_at = excluded.projected_limit_at,
             projected_warning_at = excluded.projected_warning_at, updated_at = excluded.updated_at",
        pump_id,
        h.observations,
        h.latest_test_id,
        h.latest_tested_at,
        h.leakage_factor,
        h.leakage_lower,
        h.leakage_upper,
        h.case_drain_ref_m3_s,
        h.status,
        h.trend_json,
        h.trend_direction,
        h.projected_limit_at,
        h.projected_warning_at,
        now
    )
    .execute(db)
    .await?;
    Ok(())
}

/// One pump of the fleet: its data, its type, its effective limits and its health.
#[derive(Debug, Clone)]
pub struct FleetRow {
    pub pump_id: i64,
    pub serial: String,
    pub pump_type_id: i64,
    pub pump_type: String,
    pub site: String,
    pub location: String,
    pub installed_on: Option<String>,
    pub archived_at: Option<String>,
    pub reference_pressure_pa: f64,
    pub warning_m3_s: f64,
    pub limit_m3_s: f64,
    pub limit_overridden: bool,
    pub observations: Option<i64>,
    pub latest_test_id: Option<i64>,
    pub latest_tested_at: Option<String>,
    pub leakage_factor: Option<f64>,
    pub leakage_lower: Option<f64>,
    pub leakage_upper: Option<f64>,
    pub case_drain_ref_m3_s: Option<f64>,
    pub status: Option<String>,
    pub trend_json: Option<String>,
    pub trend_direction: Option<String>,
    pub projected_limit_at: Option<String>,
    pub projected_warning_at: Option<String>,
}

/// Every pump (archived ones too when asked), by serial.
pub async fn fleet(
    pool: &SqlitePool,
    include_archived: bool,
) -> Result<Vec<FleetRow>, sqlx::Error> {
    sqlx::query_as!(
        FleetRow,
        r#"SELECT p.id AS "pump_id!", p.serial, p.pump_type_id, t.name AS pump_type, p.site,
                  p.location, p.installed_on, p.archived_at,
                  coalesce(p.limit_reference_pressure_pa, t.reference_pressure_pa) AS "reference_pressure_pa!: f64",
                  coalesce(p.limit_warning_m3_s, t.warning_m3_s) AS "warning_m3_s!: f64",
                  coalesce(p.limit_m3_s, t.limit_m3_s) AS "limit_m3_s!: f64",
                  (p.limit_m3_s IS NOT NULL) AS "limit_overridden!: bool",
                  h.observations AS "observations?", h.latest_test_id, h.latest_tested_at,
                  h.leakage_factor, h.leakage_lower, h.leakage_upper, h.case_drain_ref_m3_s,
                  h.status, h.trend_json, h.trend_direction, h.projected_limit_at,
                  h.projected_warning_at
           FROM pumps p
           JOIN pump_types t ON t.id = p.pump_type_id
           LEFT JOIN pump_health h ON h.pump_id = p.id
           WHERE ?1 OR p.archived_at IS NULL
           ORDER BY p.serial"#,
        include_archived
    )
    .fetch_all(pool)
    .await
}

/// One pump's fleet row.
pub async fn fleet_row(pool: &SqlitePool, pump_id: i64) -> Result<Option<FleetRow>, sqlx::Error> {
    sqlx::query_as!(
        FleetRow,
        r#"SELECT p.id AS "pump_id!", p.serial, p.pump_type_id, t.name AS pump_type, p.site,
                  p.location, p.installed_on, p.archived_at,
                  coalesce(p.limit_reference_pressure_pa, t.reference_pressure_pa) AS "reference_pressure_pa!: f64",
                  coalesce(p.limit_warning_m3_s, t.warning_m3_s) AS "warning_m3_s!: f64",
                  coalesce(p.limit_m3_s, t.limit_m3_s) AS "limit_m3_s!: f64",
                  (p.limit_m3_s IS NOT NULL) AS "limit_overridden!: bool",
                  h.observations AS "observations?", h.latest_test_id, h.latest_tested_at,
                  h.leakage_factor, h.leakage_lower, h.leakage_upper, h.case_drain_ref_m3_s,
                  h.status, h.trend_json, h.trend_direction, h.projected_limit_at,
                  h.projected_warning_at
           FROM pumps p
           JOIN pump_types t ON t.id = p.pump_type_id
           LEFT JOIN pump_health h ON h.pump_id = p.id
           WHERE p.id = ?1"#,
        pump_id
    )
    .fetch_optional(pool)
    .await
}
