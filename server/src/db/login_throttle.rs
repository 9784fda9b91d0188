//! `login_throttle`: the failed sign-ins the throttle counts ([`crate::auth::rate_limit`]), one
//! row per key. In the store, so that several processes on one PostgreSQL database (or one
//! SQLite file) count together; each failure is one atomic upsert of its three keys.

use super::Db;

/// A key's count: failures since it last started, and the newest one's time (Unix ms).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Count {
    pub failures: i64,
    pub last_failure_ms: i64,
}

/// The counts of the three keys of one sign-in attempt (zero for a key without a live row).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// This account from this address.
    pub pair: Count,
    /// This address, whatever the account.
    pub address: Count,
    /// This account, from whatever address.
    pub account: Count,
}

#[derive(Debug)]
struct Row {
    scope: String,
    failures: i64,
    last_failure_ms: i64,
}

fn counts(rows: Vec<Row>) -> Counts {
    let mut counts = Counts::default();
    for row in rows {
        let count = Count {
            failures: row.failures,
            last_failure_ms: row.last_failure_ms,
        };
        match row.scope.as_str() {
            "pair" => counts.pair = count,
            "address" => counts.address = count,
            _ => counts.account = count,
        }
    }
    counts
}

/// The live counts (newest failure after `since_ms`) of `account` from `address`.
pub async fn get(
    db: &Db,
    account: &str,
    address: &str,
    since_ms: i64,
) -> Result<Counts, sqlx::Error> {
    let rows = both!(db, |c| query_as!(
        Row,
        r#"SELECT scope, failures, last_failure_ms FROM login_throttle
           WHERE last_failure_ms > $3
             AND ((scope = 'pair' AND account = $1 AND address = $2)
               OR (scope = 'address' AND account = '' AND address = $2)
               OR (scope = 'account' AND account = $1 AND address = ''))"#,
        account,
        address,
        since_ms
    )
    .fetch_all(c)
    .await?);
    Ok(counts(rows))
}

/// Count a failure of `account` from `address` at `now_ms` on its three keys (a key whose newest
/// failure is at or before `since_ms` starts again at 1); the counts after it.
pub async fn record_failure(
    db: &Db,
    account: &str,
    address: &str,
    now_ms: i64,
    since_ms: i64,
) -> Result<Counts, sqlx::Error> {
    let rows = both!(db, |c| query_as!(
        Row,
        r#"INSERT INTO login_throttle (scope, account, address, failures, last_failure_ms)
           VALUES ('pair', $1, $2, 1, $3), ('address', '', $2, 1, $3),
                  ('account', $1, '', 1, $3)
           ON CONFLICT (scope, account, address) DO UPDATE SET
               failures = CASE WHEN login_throttle.last_failure_ms <= $4 THEN 1
                               ELSE login_throttle.failures + 1 END,
               last_failure_ms = excluded.last_failure_ms
           RETURNING scope, failures, last_failure_ms"#,
        account,
        address,
        now_ms,
        since_ms
    )
    .fetch_all(c)
    .await?);
    Ok(counts(rows))
}

/// A successful sign-in clears its pair's count (not the address's, nor the account's: those
/// may be someone else's failures).
pub async fn clear_pair(db: &Db, account: &str, address: &str) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "DELETE FROM login_throttle WHERE scope = 'pair' AND account = $1 AND address = $2",
        account,
        address
    )
    .execute(c)
    .await
    .map(drop))
}

/// Forget the keys whose newest failure is at or before `since_ms`.
pub async fn forget_stale(db: &Db, since_ms: i64) -> Result<u64, sqlx::Error> {
    both!(db, |c| query!(
        "DELETE FROM login_throttle WHERE last_failure_ms <= $1",
        since_ms
    )
    .execute(c)
    .await
    .map(|d| d.rows_affected()))
}
