//! `pump_health`: each pump's current health (recomputed by [`crate::fleet`]), and the fleet
//! rows that join it to the pumps and their types.

use sqlx::SqliteConnection;

use super::{Conn, Db};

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
    db: impl Into<Conn<'_>>,
    pump_id: i64,
    h: &HealthValues,
    now: &str,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "INSERT INTO pump_health (pump_id, observations, latest_test_id, latest_tested_at,
             leakage_factor, leakage_lower, leakage_upper, case_drain_ref_m3_s, status,
             trend_json, trend_direction, projected_limit_at, projected_warning_at, updated_at)
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14)
         ON CONFLICT (pump_id) DO UPDATE SET observations = excluded.observations,
             latest_test_id = excluded.latest_test_id,
             latest_tested_at = excluded.latest_tested_at,
             leakage_factor = excluded.leakage_factor, leakage_lower = excluded.leakage_lower,
             leakage_upper = excluded.leakage_upper,
             case_drain_ref_m3_s = excluded.case_drain_ref_m3_s, status = excluded.status,
             trend_json = excluded.trend_json, trend_direction = excluded.trend_direction,
             projected_limit_at = excluded.projected_limit_at,
             projected_warning_at = excluded.projected_warning_at,
             updated_at = excluded.updated_at",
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
    .execute(c)
    .await
    .map(drop))
}

/// What a pump's health said before it is recomputed (the events compare with it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoredHealth {
    pub status: Option<String>,
    pub projected_limit_at: Option<String>,
}

/// Pump `pump_id`'s stored status and projected limit date, if its health was computed before.
pub async fn stored(
    db: impl Into<Conn<'_>>,
    pump_id: i64,
) -> Result<Option<StoredHealth>, sqlx::Error> {
    both!(db, |c| query_as!(
        StoredHealth,
        "SELECT status, projected_limit_at FROM pump_health WHERE pump_id = $1",
        pump_id
    )
    .fetch_optional(c)
    .await)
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
pub async fn fleet(db: &Db, include_archived: bool) -> Result<Vec<FleetRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        FleetRow,
        r#"SELECT p.id AS "pump_id!", p.serial, p.pump_type_id, t.name AS pump_type, p.site,
                  p.location, p.installed_on, p.archived_at,
                  coalesce(p.limit_reference_pressure_pa, t.reference_pressure_pa)
                      AS "reference_pressure_pa!: f64",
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
           WHERE CAST($1 AS BOOLEAN) OR p.archived_at IS NULL
           ORDER BY p.serial"#,
        include_archived
    )
    .fetch_all(c)
    .await)
}

/// Every pump, archived ones too, by serial — what [`fleet`] gives with `include_archived`, read
/// as one row: SQLite builds the rows as one JSON text, so the whole fleet crosses from sqlx's
/// SQLite thread to the executor at once instead of row by row (1000 pumps: a few milliseconds
/// instead of 20–40). `quote()` writes each REAL with enough digits to read back the same
/// double (SQLite's JSON numbers may not). PostgreSQL sends rows as they come: [`fleet`].
pub async fn fleet_all(db: &Db) -> Result<Vec<FleetRow>, sqlx::Error> {
    let pool = match db {
        Db::Sqlite(pool) => pool,
        Db::Postgres(_) => return fleet(db, true).await,
    };
    // Not a `query!`: its one column is JSON text; the rows are checked as they are decoded.
    let text: Option<String> = sqlx::query_scalar(
        "SELECT json_group_array(json_array(
                p.id, p.serial, p.pump_type_id, t.name, p.site, p.location, p.installed_on,
                p.archived_at,
                quote(coalesce(p.limit_reference_pressure_pa, t.reference_pressure_pa)),
                quote(coalesce(p.limit_warning_m3_s, t.warning_m3_s)),
                quote(coalesce(p.limit_m3_s, t.limit_m3_s)),
                p.limit_m3_s IS NOT NULL,
                h.observations, h.latest_test_id, h.latest_tested_at,
                quote(h.leakage_factor), quote(h.leakage_lower), quote(h.leakage_upper),
                quote(h.case_drain_ref_m3_s), h.status, h.trend_json, h.trend_direction,
                h.projected_limit_at, h.projected_warning_at))
         FROM pumps p
         JOIN pump_types t ON t.id = p.pump_type_id
         LEFT JOIN pump_health h ON h.pump_id = p.id",
    )
    .fetch_one(pool)
    .await?;
    let decode = |e: String| sqlx::Error::Decode(e.into());
    let raw: Vec<RawFleetRow> = serde_json::from_str(text.as_deref().unwrap_or("[]"))
        .map_err(|e| decode(format!("the fleet's rows: {e}")))?;
    let mut rows = raw
        .into_iter()
        .map(|r| r.decode().map_err(decode))
        .collect::<Result<Vec<_>, _>>()?;
    rows.sort_by(|a, b| a.serial.cmp(&b.serial));
    Ok(rows)
}

/// A row of [`fleet_all`]'s JSON (an array, read in field order), the REALs as `quote()` wrote
/// them.
#[derive(Debug, serde::Deserialize)]
struct RawFleetRow {
    pump_id: i64,
    serial: String,
    pump_type_id: i64,
    pump_type: String,
    site: String,
    location: String,
    installed_on: Option<String>,
    archived_at: Option<String>,
    reference_pressure_pa: String,
    warning_m3_s: String,
    limit_m3_s: String,
    limit_overridden: i64,
    observations: Option<i64>,
    latest_test_id: Option<i64>,
    latest_tested_at: Option<String>,
    leakage_factor: String,
    leakage_lower: String,
    leakage_upper: String,
    case_drain_ref_m3_s: String,
    status: Option<String>,
    trend_json: Option<String>,
    trend_direction: Option<String>,
    projected_limit_at: Option<String>,
    projected_warning_at: Option<String>,
}

impl RawFleetRow {
    fn decode(self) -> Result<FleetRow, String> {
        let id = self.pump_id;
        let real = |text: &str| {
            text.parse::<f64>()
                .map_err(|_| format!("pump {id}: {text:?} is not a number"))
        };
        let nullable = |text: &str| match text {
            "NULL" => Ok(None),
            _ => real(text).map(Some),
        };
        Ok(FleetRow {
            pump_id: id,
            reference_pressure_pa: real(&self.reference_pressure_pa)?,
            warning_m3_s: real(&self.warning_m3_s)?,
            limit_m3_s: real(&self.limit_m3_s)?,
            limit_overridden: self.limit_overridden != 0,
            leakage_factor: nullable(&self.leakage_factor)?,
            leakage_lower: nullable(&self.leakage_lower)?,
            leakage_upper: nullable(&self.leakage_upper)?,
            case_drain_ref_m3_s: nullable(&self.case_drain_ref_m3_s)?,
            serial: self.serial,
            pump_type_id: self.pump_type_id,
            pump_type: self.pump_type,
            site: self.site,
            location: self.location,
            installed_on: self.installed_on,
            archived_at: self.archived_at,
            observations: self.observations,
            latest_test_id: self.latest_test_id,
            latest_tested_at: self.latest_tested_at,
            status: self.status,
            trend_json: self.trend_json,
            trend_direction: self.trend_direction,
            projected_limit_at: self.projected_limit_at,
            projected_warning_at: self.projected_warning_at,
        })
    }
}

/// One pump's fleet row.
pub async fn fleet_row(db: &Db, pump_id: i64) -> Result<Option<FleetRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        FleetRow,
        r#"SELECT p.id AS "pump_id!", p.serial, p.pump_type_id, t.name AS pump_type, p.site,
                  p.location, p.installed_on, p.archived_at,
                  coalesce(p.limit_reference_pressure_pa, t.reference_pressure_pa)
                      AS "reference_pressure_pa!: f64",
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
           WHERE p.id = $1"#,
        pump_id
    )
    .fetch_optional(c)
    .await)
}

/// PostgreSQL's fleet version: a counter that moves on with every committed change to the pumps,
/// their types or their health (triggers, `migrations/postgres/0004_fleet_version.sql`); `None`
/// on SQLite, whose counter the fleet cache reads on a connection of its own
/// ([`sqlite_fleet_version`]).
pub async fn fleet_version(db: &Db) -> Result<Option<i64>, sqlx::Error> {
    match db {
        Db::Sqlite(_) => Ok(None),
        Db::Postgres(pool) => pg_query_scalar!("SELECT n FROM fleet_version")
            .fetch_one(pool)
            .await
            .map(Some),
    }
}

/// SQLite's fleet version on `conn`: the counter that triggers move on in every transaction that
/// changes the pumps, their types or their health, whichever connection, process or tool writes
/// (`migrations/0007_fleet_version.sql`). Read outside a transaction, it is the last committed
/// value.
pub async fn sqlite_fleet_version(conn: &mut SqliteConnection) -> Result<i64, sqlx::Error> {
    // Its own text: the offline data is keyed by the query text, and PostgreSQL has this one.
    lite_query_scalar!("/* SQLite */ SELECT n FROM fleet_version")
        .fetch_one(conn)
        .await
}
