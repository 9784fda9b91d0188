//! `subscriptions`: who is told of events (a webhook or an e-mail address), for which pumps and
//! kinds, at once or as a daily digest.

use super::{Conn, Db};

/// A subscription to store.
#[derive(Debug, Clone)]
pub struct NewSubscriptionRow<'a> {
    pub name: &'a str,
    pub channel: &'a str,
    pub target: &'a str,
    pub secret: Option<&'a str>,
    pub site: Option<&'a str>,
    pub pump_type_id: Option<i64>,
    /// A JSON list of event kinds; `None`: all kinds.
    pub kinds_json: Option<&'a str>,
    pub digest: bool,
    pub created_by: i64,
}

/// A stored subscription and how many of its messages are in each state.
#[derive(Debug, Clone)]
pub struct SubscriptionRow {
    pub id: i64,
    pub name: String,
    pub channel: String,
    pub target: String,
    pub secret: Option<String>,
    pub site: Option<String>,
    pub pump_type_id: Option<i64>,
    pub kinds_json: Option<String>,
    pub digest: bool,
    pub paused: bool,
    pub created_by: i64,
    pub created_at: String,
    pub digest_sent_at: Option<String>,
    pub pending: i64,
    pub delivered: i64,
    pub failed: i64,
}

pub async fn insert(db: &Db, s: &NewSubscriptionRow<'_>, now: &str) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO subscriptions (name, channel, target, secret, site, pump_type_id,
               kinds_json, digest, created_by, created_at)
           VALUES ($1, $2, $3, $4, $5, $6, $7, CASE WHEN $8 THEN 1 ELSE 0 END, $9, $10)
           RETURNING id AS "id!""#,
        s.name,
        s.channel,
        s.target,
        s.secret,
        s.site,
        s.pump_type_id,
        s.kinds_json,
        s.digest,
        s.created_by,
        now
    )
    .fetch_one(c)
    .await)
}

/// Every subscription, or one (`id`), oldest first.
pub async fn list(
    db: impl Into<Conn<'_>>,
    id: Option<i64>,
) -> Result<Vec<SubscriptionRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        SubscriptionRow,
        r#"SELECT s.id AS "id!", s.name, s.channel, s.target, s.secret, s.site,
                  s.pump_type_id, s.kinds_json, (s.digest <> 0) AS "digest!: bool",
                  (s.paused <> 0) AS "paused!: bool", s.created_by, s.created_at,
                  s.digest_sent_at,
                  (SELECT count(*) FROM deliveries d
                   WHERE d.subscription_id = s.id AND d.state = 'pending') AS "pending!: i64",
                  (SELECT count(*) FROM deliveries d
                   WHERE d.subscription_id = s.id AND d.state = 'delivered')
                      AS "delivered!: i64",
                  (SELECT count(*) FROM deliveries d
                   WHERE d.subscription_id = s.id AND d.state = 'failed') AS "failed!: i64"
           FROM subscriptions s WHERE CAST($1 AS BIGINT) IS NULL OR s.id = $1 ORDER BY s.id"#,
        id
    )
    .fetch_all(c)
    .await)
}

pub async fn find(
    db: impl Into<Conn<'_>>,
    id: i64,
) -> Result<Option<SubscriptionRow>, sqlx::Error> {
    Ok(list(db, Some(id)).await?.into_iter().next())
}

/// The subscriptions not paused whose site and type filters let pump `pump_id` through (the
/// kinds are checked by the caller).
pub async fn active_for_pump(
    db: impl Into<Conn<'_>>,
    pump_id: i64,
) -> Result<Vec<SubscriptionRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        SubscriptionRow,
        r#"SELECT s.id AS "id!", s.name, s.channel, s.target, s.secret, s.site,
                  s.pump_type_id, s.kinds_json, (s.digest <> 0) AS "digest!: bool",
                  (s.paused <> 0) AS "paused!: bool", s.created_by, s.created_at,
                  s.digest_sent_at, CAST(0 AS BIGINT) AS "pending!: i64",
                  CAST(0 AS BIGINT) AS "delivered!: i64", CAST(0 AS BIGINT) AS "failed!: i64"
           FROM subscriptions s JOIN pumps p ON p.id = $1
           WHERE s.paused = 0 AND (s.site IS NULL OR s.site = p.site)
             AND (s.pump_type_id IS NULL OR s.pump_type_id = p.pump_type_id)
           ORDER BY s.id"#,
        pump_id
    )
    .fetch_all(c)
    .await)
}

/// Pause or resume; `Ok(false)` when there is no such subscription.
pub async fn set_paused(db: &Db, id: i64, paused: bool) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE subscriptions SET paused = CASE WHEN $2 THEN 1 ELSE 0 END WHERE id = $1",
        id,
        paused
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

/// Record that a digest went out.
pub async fn set_digest_sent(
    db: impl Into<Conn<'_>>,
    id: i64,
    at: &str,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE subscriptions SET digest_sent_at = $2 WHERE id = $1",
        id,
        at
    )
    .execute(c)
    .await
    .map(drop))
}

/// Delete a subscription and its delivery log; `Ok(false)` when there is none.
pub async fn delete(db: &Db, id: i64) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "DELETE FROM subscriptions WHERE id = $1",
        id
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}
