//! `deliveries`: each message to a subscription (an event's, a digest's, a test's), keyed by its
//! idempotency key, and how its attempts went — the delivery log.

use super::{Conn, Db};

/// A message to queue.
#[derive(Debug, Clone)]
pub struct NewDelivery<'a> {
    pub subscription_id: i64,
    pub event_id: Option<i64>,
    /// `event`, `digest` or `test`.
    pub kind: &'a str,
    pub idempotency_key: &'a str,
    pub payload_json: &'a str,
}

#[derive(Debug, Clone)]
pub struct DeliveryRow {
    pub id: i64,
    pub subscription_id: i64,
    pub event_id: Option<i64>,
    pub kind: String,
    pub idempotency_key: String,
    pub payload_json: String,
    pub job_id: Option<i64>,
    pub state: String,
    pub attempts: i64,
    pub status_code: Option<i64>,
    pub error: Option<String>,
    pub created_at: String,
    pub last_attempt_at: Option<String>,
    pub delivered_at: Option<String>,
}

/// Queue a message; `Ok(None)` when its idempotency key is queued already.
pub async fn insert(
    db: impl Into<Conn<'_>>,
    d: &NewDelivery<'_>,
    now: &str,
) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO deliveries (subscription_id, event_id, kind, idempotency_key,
               payload_json, created_at)
           VALUES ($1, $2, $3, $4, $5, $6)
           ON CONFLICT (idempotency_key) DO NOTHING RETURNING id AS "id!""#,
        d.subscription_id,
        d.event_id,
        d.kind,
        d.idempotency_key,
        d.payload_json,
        now
    )
    .fetch_optional(c)
    .await)
}

/// The job that sends delivery `id`.
pub async fn set_job(db: impl Into<Conn<'_>>, id: i64, job_id: i64) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE deliveries SET job_id = $2 WHERE id = $1",
        id,
        job_id
    )
    .execute(c)
    .await
    .map(drop))
}

/// The body to send (a digest's is made at its first attempt, then kept for the retries).
pub async fn set_payload(
    db: impl Into<Conn<'_>>,
    id: i64,
    payload_json: &str,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE deliveries SET payload_json = $2 WHERE id = $1",
        id,
        payload_json
    )
    .execute(c)
    .await
    .map(drop))
}

/// One attempt's outcome: the state after it (`pending` while it is retried), the status code
/// and the error.
#[derive(Debug, Clone, Copy)]
pub struct Attempt<'a> {
    pub state: &'a str,
    pub status_code: Option<i64>,
    pub error: Option<&'a str>,
}

pub async fn record_attempt(
    db: impl Into<Conn<'_>>,
    id: i64,
    a: Attempt<'_>,
    now: &str,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE deliveries SET state = $2, status_code = $3, error = $4,
             attempts = attempts + 1, last_attempt_at = $5,
             delivered_at = CASE WHEN $2 = 'delivered' THEN $5 ELSE delivered_at END
         WHERE id = $1",
        id,
        a.state,
        a.status_code,
        a.error,
        now
    )
    .execute(c)
    .await
    .map(drop))
}

/// Mark a message failed without an attempt (its subscription was paused).
pub async fn fail(
    db: impl Into<Conn<'_>>,
    id: i64,
    error: &str,
    now: &str,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE deliveries SET state = 'failed', error = $2, last_attempt_at = $3
         WHERE id = $1",
        id,
        error,
        now
    )
    .execute(c)
    .await
    .map(drop))
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<DeliveryRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        DeliveryRow,
        r#"SELECT id AS "id!", subscription_id, event_id, kind, idempotency_key, payload_json,
                  job_id, state, attempts, status_code, error, created_at, last_attempt_at,
                  delivered_at
           FROM deliveries WHERE id = $1"#,
        id
    )
    .fetch_optional(c)
    .await)
}

/// A subscription's newest messages first.
pub async fn list_for_subscription(
    db: &Db,
    subscription_id: i64,
    limit: i64,
) -> Result<Vec<DeliveryRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        DeliveryRow,
        r#"SELECT id AS "id!", subscription_id, event_id, kind, idempotency_key, payload_json,
                  job_id, state, attempts, status_code, error, created_at, last_attempt_at,
                  delivered_at
           FROM deliveries WHERE subscription_id = $1 ORDER BY id DESC LIMIT $2"#,
        subscription_id,
        limit
    )
    .fetch_all(c)
    .await)
}

/// Mark failed every message still pending whose `deliver` job has ended without sending it —
/// cancelled by a user (`cancelled: …`), or failed outside the job's own bookkeeping (its process
/// died too often, its request could not be read): it will never be sent, so the log must not
/// say "pending" for ever. Run before the log is read, so it shows what is true. How many.
pub async fn settle_ended_jobs(db: impl Into<Conn<'_>>, now: &str) -> Result<u64, sqlx::Error> {
    both!(db, |c| query!(
        r#"UPDATE deliveries
           SET state = 'failed', last_attempt_at = $1,
               error = (SELECT CASE j.state
                            WHEN 'cancelled' THEN 'cancelled: its deliver job ' || j.id
                                                  || ' was cancelled before it was sent'
                            ELSE 'its deliver job ' || j.id || ' failed: '
                                 || coalesce(j.error, 'no reason recorded') END
                        FROM jobs j WHERE j.id = deliveries.job_id)
           WHERE state = 'pending'
             AND job_id IN (SELECT id FROM jobs WHERE state IN ('cancelled', 'failed'))"#,
        now
    )
    .execute(c)
    .await
    .map(|r| r.rows_affected()))
}
