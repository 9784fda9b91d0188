//! `jobs`: the persistent queue. Claiming is one `UPDATE … RETURNING` on the oldest claimable
//! row, atomic under SQLite's single writer (PostgreSQL will take `FOR UPDATE SKIP LOCKED` in the
//! same place); a worker holds a job by its lease, which it renews while the job runs.

use super::{Conn, Db, Tx};
use serde::Serialize;

/// A job as the API shows it.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct JobRow {
    pub id: i64,
    pub kind: String,
    /// What was asked (the job's request, JSON).
    #[serde(skip)]
    pub payload_json: String,
    /// queued, running, succeeded, failed or cancelled.
    pub state: String,
    /// 0–1.
    pub progress: f64,
    pub message: String,
    pub attempts: i64,
    pub max_attempts: i64,
    #[serde(skip)]
    pub run_after_ms: i64,
    #[serde(skip)]
    pub lease_owner: Option<String>,
    #[serde(skip)]
    pub lease_expires_ms: Option<i64>,
    pub heartbeat_at: Option<String>,
    pub cancel_requested: bool,
    pub error: Option<String>,
    #[serde(skip)]
    pub result_json: Option<String>,
    pub created_by: Option<i64>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
}

impl JobRow {
    pub fn is_finished(&self) -> bool {
        matches!(self.state.as_str(), "succeeded" | "failed" | "cancelled")
    }
}

/// A job a worker has just claimed.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub id: i64,
    pub kind: String,
    pub payload_json: String,
    pub attempts: i64,
    pub max_attempts: i64,
    /// Runs cut short by the death of their process, this claim's included.
    pub interruptions: i64,
    pub cancel_requested: bool,
    pub created_by: Option<i64>,
}

pub async fn insert(
    db: impl Into<Conn<'_>>,
    kind: &str,
    payload_json: &str,
    max_attempts: i64,
    created_by: Option<i64>,
) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO jobs (kind, payload_json, max_attempts, created_by)
           VALUES ($1, $2, $3, $4) RETURNING id AS "id!""#,
        kind,
        payload_json,
        max_attempts,
        created_by
    )
    .fetch_one(c)
    .await)
}

/// Jobs of a user that are not finished (for the per-user queue bound); the parts a job queued
/// itself count as that one job.
pub async fn open_for_user(db: impl Into<Conn<'_>>, user_id: i64) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"SELECT count(*) AS "n!: i64" FROM jobs
           WHERE created_by = $1 AND state IN ('queued', 'running')
             AND parent_id IS NULL"#,
        user_id
    )
    .fetch_one(c)
    .await)
}

/// Claim the oldest job that is queued and due, or running with an expired lease (taking it
/// over from a process that died counts an interruption, not an attempt), or waiting for its
/// parts and due for a look at them (neither).
pub async fn claim(
    db: &Db,
    owner: &str,
    now_ms: i64,
    lease_ms: i64,
    now: &str,
) -> Result<Option<Claimed>, sqlx::Error> {
    let lease_expires_ms = now_ms + lease_ms;
    // Dialect: SQLite has no `FOR UPDATE SKIP LOCKED` (nor needs it: one writer at a time); on
    // PostgreSQL it keeps two workers claiming at once from taking the same job.
    on!(
        db,
        |c| lite_query_as!(
            Claimed,
            r#"UPDATE jobs SET state = 'running', lease_owner = $1,
                   attempts = attempts + CASE WHEN state = 'queued' THEN 1 ELSE 0 END,
                   interruptions = interruptions
                       + CASE WHEN state = 'running' AND waiting = 0 THEN 1 ELSE 0 END,
                   lease_expires_ms = $2, heartbeat_at = $3, started_at = coalesce(started_at, $3),
                   message = CASE WHEN state = 'running' AND waiting = 0
                                  THEN 'resumed after an interrupted run' ELSE message END,
                   waiting = 0
               WHERE id = (SELECT id FROM jobs
                           WHERE (state = 'queued' AND run_after_ms <= $4)
                              OR (state = 'running' AND lease_expires_ms < $4)
                           ORDER BY id LIMIT 1)
               RETURNING id AS "id!", kind AS "kind!", payload_json AS "payload_json!",
                         attempts AS "attempts!", max_attempts AS "max_attempts!",
                         interruptions AS "interruptions!",
                         (cancel_requested <> 0) AS "cancel_requested!: bool", created_by"#,
            owner,
            lease_expires_ms,
            now,
            now_ms
        )
        .fetch_optional(c)
        .await,
        |c| pg_query_as!(
            Claimed,
            r#"UPDATE jobs SET state = 'running', lease_owner = $1,
                   attempts = attempts + CASE WHEN state = 'queued' THEN 1 ELSE 0 END,
                   interruptions = interruptions
                       + CASE WHEN state = 'running' AND waiting = 0 THEN 1 ELSE 0 END,
                   lease_expires_ms = $2, heartbeat_at = $3, started_at = coalesce(started_at, $3),
                   message = CASE WHEN state = 'running' AND waiting = 0
                                  THEN 'resumed after an interrupted run' ELSE message END,
                   waiting = 0
               WHERE id = (SELECT id FROM jobs
                           WHERE (state = 'queued' AND run_after_ms <= $4)
                              OR (state = 'running' AND lease_expires_ms < $4)
                           ORDER BY id LIMIT 1
                           FOR UPDATE SKIP LOCKED)
               RETURNING id AS "id!", kind AS "kind!", payload_json AS "payload_json!",
                         attempts AS "attempts!", max_attempts AS "max_attempts!",
                         interruptions AS "interruptions!",
                         (cancel_requested <> 0) AS "cancel_requested!: bool", created_by"#,
            owner,
            lease_expires_ms,
            now,
            now_ms
        )
        .fetch_optional(c)
        .await,
    )
}

/// Write progress and renew the lease; `Ok(None)` when the lease is lost (another worker took
/// the job over, or it was finished), else whether cancellation was requested.
pub async fn heartbeat(
    db: &Db,
    id: i64,
    owner: &str,
    progress: f64,
    message: &str,
    lease_expires_ms: i64,
    now: &str,
) -> Result<Option<bool>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"UPDATE jobs SET progress = $3, message = $4, lease_expires_ms = $5,
               heartbeat_at = $6
           WHERE id = $1 AND lease_owner = $2 AND state = 'running'
           RETURNING (cancel_requested <> 0) AS "cancel_requested!: bool""#,
        id,
        owner,
        progress,
        message,
        lease_expires_ms,
        now
    )
    .fetch_optional(c)
    .await)
}

/// How a job ended, for [`finish`].
#[derive(Debug, Clone, Copy)]
pub struct Ending<'a> {
    /// succeeded, failed or cancelled.
    pub state: &'a str,
    pub message: &'a str,
    pub error: Option<&'a str>,
    /// What it made (JSON), for a job that succeeded.
    pub result_json: Option<&'a str>,
}

/// End a job this worker holds, inside the transaction that wrote its results: `Ok(false)` (and
/// the caller rolls back) when the lease was lost meanwhile.
pub async fn finish(
    tx: &mut Tx,
    id: i64,
    owner: &str,
    ending: Ending<'_>,
    now: &str,
) -> Result<bool, sqlx::Error> {
    let Ending {
        state,
        message,
        error,
        result_json,
    } = ending;
    let affected = both!(&mut *tx, |c| query!(
        "UPDATE jobs SET state = $3, message = $4, error = $5, result_json = $6,
             finished_at = $7,
             progress = CASE WHEN $3 = 'succeeded' THEN 1.0 ELSE progress END,
             lease_owner = NULL, lease_expires_ms = NULL
         WHERE id = $1 AND lease_owner = $2 AND state = 'running'",
        id,
        owner,
        state,
        message,
        error,
        result_json,
        now
    )
    .execute(c)
    .await?
    .rows_affected());
    if affected == 1 {
        part_ended(tx, id, state != "succeeded", now).await?;
    }
    Ok(affected == 1)
}

/// How far the parts of a job are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PartsTally {
    pub total: i64,
    /// Succeeded, failed or cancelled.
    pub ended: i64,
    /// Failed or cancelled.
    pub unsuccessful: i64,
}

pub async fn parts_tally(
    db: impl Into<Conn<'_>>,
    parent_id: i64,
) -> Result<PartsTally, sqlx::Error> {
    both!(db, |c| query_as!(
        PartsTally,
        r#"SELECT count(*) AS "total!: i64",
                  count(*) FILTER (WHERE state IN ('succeeded', 'failed', 'cancelled'))
                      AS "ended!: i64",
                  count(*) FILTER (WHERE state IN ('failed', 'cancelled'))
                      AS "unsuccessful!: i64"
           FROM jobs WHERE parent_id = $1"#,
        parent_id
    )
    .fetch_one(c)
    .await)
}

/// A part of a job has ended (in the transaction that ended it): the parent, if it is waiting,
/// shows how many parts have ended, and is woken (due at once) when this was the last one or it
/// did not succeed.
async fn part_ended(
    tx: &mut Tx,
    id: i64,
    unsuccessful: bool,
    now: &str,
) -> Result<(), sqlx::Error> {
    let parent = both!(&mut *tx, |c| query_scalar!(
        "SELECT parent_id FROM jobs WHERE id = $1",
        id
    )
    .fetch_one(c)
    .await?);
    let Some(parent) = parent else {
        return Ok(());
    };
    let tally = parts_tally(&mut *tx, parent).await?;
    let wake = unsuccessful || tally.ended >= tally.total;
    let progress = parts_progress(tally);
    let message = format!("{} of {} parts done", tally.ended, tally.total);
    both!(&mut *tx, |c| query!(
        "UPDATE jobs SET progress = $2, message = $3, heartbeat_at = $4,
             lease_expires_ms = CASE WHEN $5 THEN 0 ELSE lease_expires_ms END
         WHERE id = $1 AND state = 'running' AND waiting = 1",
        parent,
        progress,
        message,
        now,
        wake
    )
    .execute(c)
    .await
    .map(drop))
}

/// A waiting job's progress from its parts: 2 % for queuing them, 96 % for the parts, the rest
/// for the job's own end.
pub fn parts_progress(tally: PartsTally) -> f64 {
    0.02 + 0.96 * tally.ended as f64 / tally.total.max(1) as f64
}

/// Queue a part of job `parent_id` (in the parent's transaction).
pub async fn insert_part(
    tx: &mut Tx,
    parent_id: i64,
    kind: &str,
    payload_json: &str,
    max_attempts: i64,
    created_by: Option<i64>,
) -> Result<i64, sqlx::Error> {
    both!(tx, |c| query_scalar!(
        r#"INSERT INTO jobs (kind, payload_json, max_attempts, created_by, parent_id)
           VALUES ($1, $2, $3, $4, $5) RETURNING id AS "id!""#,
        kind,
        payload_json,
        max_attempts,
        created_by,
        parent_id
    )
    .fetch_one(c)
    .await)
}

/// Queue a job that only the server queues (no user's, no parent), due at `run_after_ms`.
pub async fn insert_due(
    db: impl Into<Conn<'_>>,
    kind: &str,
    payload_json: &str,
    max_attempts: i64,
    run_after_ms: i64,
) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO jobs (kind, payload_json, max_attempts, run_after_ms)
           VALUES ($1, $2, $3, $4) RETURNING id AS "id!""#,
        kind,
        payload_json,
        max_attempts,
        run_after_ms
    )
    .fetch_one(c)
    .await)
}

/// A part as its parent reads it.
#[derive(Debug, Clone)]
pub struct Part {
    pub id: i64,
    pub state: String,
    pub error: Option<String>,
    pub result_json: Option<String>,
}

/// The parts of job `parent_id`, in the order they were queued.
pub async fn parts_of(db: impl Into<Conn<'_>>, parent_id: i64) -> Result<Vec<Part>, sqlx::Error> {
    both!(db, |c| query_as!(
        Part,
        r#"SELECT id AS "id!", state, error, result_json FROM jobs
           WHERE parent_id = $1 ORDER BY id"#,
        parent_id
    )
    .fetch_all(c)
    .await)
}

/// Hand the work of a held job to its parts (in the transaction that queued them, or after a
/// look at them): the job stays running but holds no worker (no lease owner) and waits. It is
/// due again at `recheck_ms`, or at once if its parts have all ended, one did not succeed, or it
/// was asked to stop — so a part that ended before this commits is not missed. `Ok(false)` (and
/// the caller rolls back) when the lease was lost meanwhile.
pub async fn wait_for_parts(
    tx: &mut Tx,
    id: i64,
    owner: &str,
    progress: f64,
    message: &str,
    recheck_ms: i64,
    now: &str,
) -> Result<bool, sqlx::Error> {
    let affected = both!(tx, |c| query!(
        "UPDATE jobs SET waiting = 1, lease_owner = NULL, progress = $3, message = $4,
             heartbeat_at = $5,
             lease_expires_ms = CASE
                 WHEN cancel_requested = 1
                   OR NOT EXISTS (SELECT 1 FROM jobs c WHERE c.parent_id = $1
                                  AND c.state IN ('queued', 'running'))
                   OR EXISTS (SELECT 1 FROM jobs c WHERE c.parent_id = $1
                              AND c.state IN ('failed', 'cancelled'))
                 THEN 0 ELSE CAST($6 AS BIGINT) END
         WHERE id = $1 AND lease_owner = $2 AND state = 'running'",
        id,
        owner,
        progress,
        message,
        now,
        recheck_ms
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

/// Stop the parts of job `parent_id` that have not ended: queued ones end cancelled at once,
/// running ones are asked to stop (as [`request_cancel`] does).
pub async fn cancel_parts(
    db: impl Into<Conn<'_>>,
    parent_id: i64,
    now: &str,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE jobs SET
             state = CASE WHEN state = 'queued' THEN 'cancelled' ELSE state END,
             finished_at = CASE WHEN state = 'queued' THEN $2 ELSE finished_at END,
             message = CASE WHEN state = 'queued' THEN 'cancelled before it started'
                            ELSE message END,
             cancel_requested = 1
         WHERE parent_id = $1 AND state IN ('queued', 'running')",
        parent_id,
        now
    )
    .execute(c)
    .await
    .map(drop))
}

/// Put a held job back in the queue, due at `run_after_ms`: after a failed attempt (`attempts`
/// kept) or at shutdown (`refund_attempt`: the interrupted run does not count).
pub async fn requeue(
    db: &Db,
    id: i64,
    owner: &str,
    message: &str,
    error: Option<&str>,
    run_after_ms: i64,
    refund_attempt: bool,
) -> Result<bool, sqlx::Error> {
    let refund = i64::from(refund_attempt);
    let affected = both!(db, |c| query!(
        "UPDATE jobs SET state = 'queued', message = $3, error = $4, run_after_ms = $5,
             attempts = attempts - $6, lease_owner = NULL, lease_expires_ms = NULL
         WHERE id = $1 AND lease_owner = $2 AND state = 'running'",
        id,
        owner,
        message,
        error,
        run_after_ms,
        refund
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

/// Cancel: a queued job ends at once; a running one is asked to stop (its worker sees the flag
/// at the next heartbeat; one waiting for its parts is due at once). Its parts are stopped too,
/// and the parent of a part is woken to see it ended. `Ok(None)` when there is no such job.
pub async fn request_cancel(db: &Db, id: i64, now: &str) -> Result<Option<JobRow>, sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE jobs SET
             state = CASE WHEN state = 'queued' THEN 'cancelled' ELSE state END,
             finished_at = CASE WHEN state = 'queued' THEN $2 ELSE finished_at END,
             message = CASE WHEN state = 'queued' THEN 'cancelled before it started'
                            ELSE message END,
             cancel_requested = CASE WHEN state IN ('queued', 'running') THEN 1
                                     ELSE cancel_requested END,
             lease_expires_ms = CASE WHEN state = 'running' AND waiting = 1 THEN 0
                                     ELSE lease_expires_ms END
         WHERE id = $1",
        id,
        now
    )
    .execute(c)
    .await
    .map(drop)?);
    cancel_parts(db, id, now).await?;
    both!(db, |c| query!(
        "UPDATE jobs SET lease_expires_ms = 0
         WHERE id = (SELECT parent_id FROM jobs WHERE id = $1)
           AND state = 'running' AND waiting = 1",
        id
    )
    .execute(c)
    .await
    .map(drop)?);
    find(db, id).await
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<JobRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        JobRow,
        r#"SELECT id, kind, payload_json, state, progress, message, attempts, max_attempts,
                  run_after_ms, lease_owner, lease_expires_ms, heartbeat_at,
                  (cancel_requested <> 0) AS "cancel_requested!: bool", error, result_json,
                  created_by, created_at, started_at, finished_at
           FROM jobs WHERE id = $1"#,
        id
    )
    .fetch_optional(c)
    .await)
}

/// Newest first, filtered by state and kind when given.
pub async fn list(
    db: &Db,
    state: Option<&str>,
    kind: Option<&str>,
    limit: i64,
    before_id: Option<i64>,
) -> Result<Vec<JobRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        JobRow,
        r#"SELECT id, kind, payload_json, state, progress, message, attempts, max_attempts,
                  run_after_ms, lease_owner, lease_expires_ms, heartbeat_at,
                  (cancel_requested <> 0) AS "cancel_requested!: bool", error, result_json,
                  created_by, created_at, started_at, finished_at
           FROM jobs
           WHERE (CAST($1 AS TEXT) IS NULL OR state = $1)
             AND (CAST($2 AS TEXT) IS NULL OR kind = $2)
             AND (CAST($4 AS BIGINT) IS NULL OR id < $4)
           ORDER BY id DESC LIMIT $3"#,
        state,
        kind,
        limit,
        before_id
    )
    .fetch_all(c)
    .await)
}

/// Counts by state (for the health check and tests).
pub async fn count_in_state(db: &Db, state: &str) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"SELECT count(*) AS "n!: i64" FROM jobs WHERE state = $1"#,
        state
    )
    .fetch_one(c)
    .await)
}
