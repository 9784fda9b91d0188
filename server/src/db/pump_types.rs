//! `pump_types`: a parameter set, default limits, and the active estimator.

use super::{Conn, Db};

#[derive(Debug, Clone)]
pub struct PumpTypeRow {
    pub id: i64,
    pub name: String,
    pub params_json: String,
    pub reference_pressure_pa: f64,
    pub warning_m3_s: f64,
    pub limit_m3_s: f64,
    pub active_estimator_id: Option<i64>,
    pub created_at: String,
    /// The oil as the API took it (`OilSpec` JSON), if known.
    pub oil_json: Option<String>,
}

/// A type to insert or the new values of one (validated by the caller).
#[derive(Debug)]
pub struct PumpTypeValues<'a> {
    pub name: &'a str,
    pub params_json: &'a str,
    pub reference_pressure_pa: f64,
    pub warning_m3_s: f64,
    pub limit_m3_s: f64,
    pub oil_json: Option<&'a str>,
}

/// `Ok(None)` when the name is taken.
pub async fn insert(
    db: impl Into<Conn<'_>>,
    v: &PumpTypeValues<'_>,
) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO pump_types (name, params_json, reference_pressure_pa, warning_m3_s,
               limit_m3_s, oil_json)
           VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (name) DO NOTHING RETURNING id AS "id!""#,
        v.name,
        v.params_json,
        v.reference_pressure_pa,
        v.warning_m3_s,
        v.limit_m3_s,
        v.oil_json
    )
    .fetch_optional(c)
    .await)
}

pub async fn update(
    db: impl Into<Conn<'_>>,
    id: i64,
    v: &PumpTypeValues<'_>,
) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE pump_types SET name = $2, params_json = $3, reference_pressure_pa = $4,
             warning_m3_s = $5, limit_m3_s = $6, oil_json = $7 WHERE id = $1",
        id,
        v.name,
        v.params_json,
        v.reference_pressure_pa,
        v.warning_m3_s,
        v.limit_m3_s,
        v.oil_json
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<PumpTypeRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        PumpTypeRow,
        "SELECT id, name, params_json, reference_pressure_pa, warning_m3_s, limit_m3_s,
                active_estimator_id, created_at, oil_json
         FROM pump_types WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await)
}

pub async fn find_by_name(db: &Db, name: &str) -> Result<Option<PumpTypeRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        PumpTypeRow,
        "SELECT id, name, params_json, reference_pressure_pa, warning_m3_s, limit_m3_s,
                active_estimator_id, created_at, oil_json
         FROM pump_types WHERE name = $1",
        name
    )
    .fetch_optional(c)
    .await)
}

pub async fn list(db: &Db) -> Result<Vec<PumpTypeRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        PumpTypeRow,
        "SELECT id, name, params_json, reference_pressure_pa, warning_m3_s, limit_m3_s,
                active_estimator_id, created_at, oil_json
         FROM pump_types ORDER BY name"
    )
    .fetch_all(c)
    .await)
}

pub async fn set_active_estimator(
    db: impl Into<Conn<'_>>,
    id: i64,
    estimator_id: i64,
) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE pump_types SET active_estimator_id = $2 WHERE id = $1",
        id,
        estimator_id
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}
