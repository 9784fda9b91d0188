//! `pumps`: one row per serial number.

use super::Conn;

#[derive(Debug, Clone)]
pub struct PumpRow {
    pub id: i64,
    pub serial: String,
    pub pump_type_id: i64,
    pub site: String,
    pub location: String,
    pub installed_on: Option<String>,
    pub limit_reference_pressure_pa: Option<f64>,
    pub limit_warning_m3_s: Option<f64>,
    pub limit_m3_s: Option<f64>,
    pub notes: String,
    pub archived_at: Option<String>,
    pub created_at: String,
    pub updated_at: String,
}

/// A pump's values as stored (checked by the caller).
#[derive(Debug, Clone)]
pub struct PumpValues {
    pub serial: String,
    pub pump_type_id: i64,
    pub site: String,
    pub location: String,
    pub installed_on: Option<String>,
    /// (reference pressure Pa, warning m³/s, limit m³/s), or the type's.
    pub limit: Option<(f64, f64, f64)>,
    pub notes: String,
}

/// `Ok(None)` when the serial is taken.
pub async fn insert(db: impl Into<Conn<'_>>, v: &PumpValues) -> Result<Option<i64>, sqlx::Error> {
    let (p, w, l) = split(v.limit);
    both!(db, |c| query_scalar!(
        r#"INSERT INTO pumps (serial, pump_type_id, site, location, installed_on,
               limit_reference_pressure_pa, limit_warning_m3_s, limit_m3_s, notes)
           VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) ON CONFLICT (serial) DO NOTHING
           RETURNING id AS "id!""#,
        v.serial,
        v.pump_type_id,
        v.site,
        v.location,
        v.installed_on,
        p,
        w,
        l,
        v.notes
    )
    .fetch_optional(c)
    .await)
}

fn split(limit: Option<(f64, f64, f64)>) -> (Option<f64>, Option<f64>, Option<f64>) {
    match limit {
        Some((p, w, l)) => (Some(p), Some(w), Some(l)),
        None => (None, None, None),
    }
}

/// Replace the values; `Err` with a unique violation when the new serial is taken.
pub async fn update(
    db: impl Into<Conn<'_>>,
    id: i64,
    v: &PumpValues,
    now: &str,
) -> Result<bool, sqlx::Error> {
    let (p, w, l) = split(v.limit);
    let affected = both!(db, |c| query!(
        "UPDATE pumps SET serial = $2, pump_type_id = $3, site = $4, location = $5,
             installed_on = $6, limit_reference_pressure_pa = $7, limit_warning_m3_s = $8,
             limit_m3_s = $9, notes = $10, updated_at = $11
         WHERE id = $1",
        id,
        v.serial,
        v.pump_type_id,
        v.site,
        v.location,
        v.installed_on,
        p,
        w,
        l,
        v.notes,
        now
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

/// Archive (`Some(now)`) or restore (`None`).
pub async fn set_archived(
    db: impl Into<Conn<'_>>,
    id: i64,
    archived_at: Option<&str>,
) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE pumps SET archived_at = $2, updated_at = coalesce($2, updated_at)
         WHERE id = $1",
        id,
        archived_at
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<PumpRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        PumpRow,
        "SELECT id, serial, pump_type_id, site, location, installed_on,
                limit_reference_pressure_pa, limit_warning_m3_s, limit_m3_s, notes, archived_at,
                created_at, updated_at
         FROM pumps WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await)
}

pub async fn find_by_serial(
    db: impl Into<Conn<'_>>,
    serial: &str,
) -> Result<Option<PumpRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        PumpRow,
        "SELECT id, serial, pump_type_id, site, location, installed_on,
                limit_reference_pressure_pa, limit_warning_m3_s, limit_m3_s, notes, archived_at,
                created_at, updated_at
         FROM pumps WHERE serial = $1",
        serial
    )
    .fetch_optional(c)
    .await)
}

/// Ids of the pumps of a type (for re-assessing them).
pub async fn ids_of_type(
    db: impl Into<Conn<'_>>,
    pump_type_id: i64,
) -> Result<Vec<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        "SELECT id FROM pumps WHERE pump_type_id = $1 ORDER BY id",
        pump_type_id
    )
    .fetch_all(c)
    .await)
}
