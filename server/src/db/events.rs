//! `events`: what happened to a pump that someone may have to act on (`crate::alerts`), and
//! their acknowledgement.

use super::{Conn, Db};

/// An event to record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewEvent {
    pub pump_id: i64,
    pub kind: &'static str,
    pub old_state: Option<String>,
    pub new_state: Option<String>,
    pub test_id: Option<i64>,
    pub assessment_id: Option<i64>,
    pub estimator_id: Option<i64>,
    pub tested_at: Option<String>,
    pub leakage_factor: Option<f64>,
    pub case_drain_ref_m3_s: Option<f64>,
    pub reference_pressure_pa: Option<f64>,
    pub warning_m3_s: Option<f64>,
    pub limit_m3_s: Option<f64>,
    pub projected_limit_at: Option<String>,
    pub detail: String,
    /// Set for an event a retried job could record twice: the second is not recorded.
    pub dedup_key: Option<String>,
}

/// A stored event with its pump.
#[derive(Debug, Clone)]
pub struct EventRow {
    pub id: i64,
    pub pump_id: i64,
    pub serial: String,
    pub site: String,
    pub pump_type_id: i64,
    pub pump_type: String,
    pub kind: String,
    pub old_state: Option<String>,
    pub new_state: Option<String>,
    pub test_id: Option<i64>,
    pub assessment_id: Option<i64>,
    pub estimator_id: Option<i64>,
    pub tested_at: Option<String>,
    pub leakage_factor: Option<f64>,
    pub case_drain_ref_m3_s: Option<f64>,
    pub reference_pressure_pa: Option<f64>,
    pub warning_m3_s: Option<f64>,
    pub limit_m3_s: Option<f64>,
    pub projected_limit_at: Option<String>,
    pub detail: String,
    pub created_at: String,
    pub acknowledged_at: Option<String>,
    pub acknowledged_by: Option<String>,
    pub ack_note: Option<String>,
}

/// Record `e`; `Ok(None)` when its `dedup_key` was recorded before.
pub async fn insert(
    db: impl Into<Conn<'_>>,
    e: &NewEvent,
    now: &str,
) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO events (pump_id, kind, old_state, new_state, test_id, assessment_id,
               estimator_id, tested_at, leakage_factor, case_drain_ref_m3_s,
               reference_pressure_pa, warning_m3_s, limit_m3_s, projected_limit_at, detail,
               dedup_key, created_at)
           VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17)
           ON CONFLICT (dedup_key) DO NOTHING RETURNING id AS "id!""#,
        e.pump_id,
        e.kind,
        e.old_state,
        e.new_state,
        e.test_id,
        e.assessment_id,
        e.estimator_id,
        e.tested_at,
        e.leakage_factor,
        e.case_drain_ref_m3_s,
        e.reference_pressure_pa,
        e.warning_m3_s,
        e.limit_m3_s,
        e.projected_limit_at,
        e.detail,
        e.dedup_key,
        now
    )
    .fetch_optional(c)
    .await)
}

/// Which events to list.
#[derive(Debug, Clone, Default)]
pub struct EventFilter<'a> {
    pub site: Option<&'a str>,
    pub pump_id: Option<i64>,
    /// Only those not acknowledged.
    pub open: bool,
    /// Only those recorded after this instant (digests).
    pub after: Option<&'a str>,
    /// Only those recorded up to this instant (digests).
    pub until: Option<&'a str>,
    pub limit: i64,
}

/// Events, those not acknowledged first, then newest first.
pub async fn list(
    db: impl Into<Conn<'_>>,
    f: &EventFilter<'_>,
) -> Result<Vec<EventRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        EventRow,
        r#"SELECT e.id AS "id!", e.pump_id, p.serial, p.site, p.pump_type_id,
                  t.name AS pump_type, e.kind, e.old_state, e.new_state, e.test_id,
                  e.assessment_id, e.estimator_id, e.tested_at, e.leakage_factor,
                  e.case_drain_ref_m3_s, e.reference_pressure_pa, e.warning_m3_s,
                  e.limit_m3_s, e.projected_limit_at, e.detail, e.created_at,
                  e.acknowledged_at, u.username AS "acknowledged_by?", e.ack_note
           FROM events e
           JOIN pumps p ON p.id = e.pump_id
           JOIN pump_types t ON t.id = p.pump_type_id
           LEFT JOIN users u ON u.id = e.acknowledged_by
           WHERE (CAST($1 AS TEXT) IS NULL OR p.site = $1)
             AND (CAST($2 AS BIGINT) IS NULL OR e.pump_id = $2)
             AND (NOT CAST($3 AS BOOLEAN) OR e.acknowledged_at IS NULL)
             AND (CAST($4 AS TEXT) IS NULL OR e.created_at > $4)
             AND (CAST($5 AS TEXT) IS NULL OR e.created_at <= $5)
           ORDER BY e.acknowledged_at IS NOT NULL, e.id DESC
           LIMIT $6"#,
        f.site,
        f.pump_id,
        f.open,
        f.after,
        f.until,
        f.limit
    )
    .fetch_all(c)
    .await)
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<EventRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        EventRow,
        r#"SELECT e.id AS "id!", e.pump_id, p.serial, p.site, p.pump_type_id,
                  t.name AS pump_type, e.kind, e.old_state, e.new_state, e.test_id,
                  e.assessment_id, e.estimator_id, e.tested_at, e.leakage_factor,
                  e.case_drain_ref_m3_s, e.reference_pressure_pa, e.warning_m3_s,
                  e.limit_m3_s, e.projected_limit_at, e.detail, e.created_at,
                  e.acknowledged_at, u.username AS "acknowledged_by?", e.ack_note
           FROM events e
           JOIN pumps p ON p.id = e.pump_id
           JOIN pump_types t ON t.id = p.pump_type_id
           LEFT JOIN users u ON u.id = e.acknowledged_by
           WHERE e.id = $1"#,
        id
    )
    .fetch_optional(c)
    .await)
}

/// Acknowledge event `id`: `Ok(false)` when it was acknowledged before (or is not there).
pub async fn acknowledge(
    db: &Db,
    id: i64,
    user_id: i64,
    note: &str,
    now: &str,
) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE events SET acknowledged_at = $2, acknowledged_by = $3, ack_note = $4
         WHERE id = $1 AND acknowledged_at IS NULL",
        id,
        now,
        user_id,
        note
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}
