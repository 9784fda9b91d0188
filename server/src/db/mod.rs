//! The SQLite store: connecting, migrating, and one module of named queries per table.
//!
//! Settings, and why: WAL, so readers never wait for the writer and a crash loses nothing that
//! was committed; `synchronous = FULL`, because in WAL mode NORMAL may lose the last commits on
//! a power cut, and a test bench that got a 2xx for an upload must find it stored (a commit
//! costs one more fsync, well under a millisecond on the machines we measured); foreign keys on;
//! a 5 s busy timeout, so concurrent writers queue instead of failing.

pub mod api_tokens;
pub mod assessments;
pub mod blobs;
pub mod datasets;
pub mod estimators;
pub mod jobs;
pub mod leakage_tests;
pub mod pump_health;
pub mod pump_types;
pub mod pumps;
pub mod sessions;
pub mod simulations;
pub mod step_tests;
pub mod users;

use std::{path::Path, str::FromStr, time::Duration};

use sqlx::{
    SqlitePool,
    sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous},
};

/// Open (creating the file and its folder if missing) and migrate the database at `url`, e.g.
/// `sqlite:pumpwatch.db`.
pub async fn connect(url: &str) -> Result<SqlitePool, sqlx::Error> {
    let options = SqliteConnectOptions::from_str(url)?
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Full)
        .foreign_keys(true)
        .busy_timeout(Duration::from_secs(5));
    if let Some(folder) = Path::new(options.get_filename()).parent()
        && !folder.as_os_str().is_empty()
    {
        std::fs::create_dir_all(folder).map_err(sqlx::Error::Io)?;
    }
    let pool = SqlitePoolOptions::new()
        .max_connections(8)
        .connect_with(options)
        .await?;
    MIGRATOR.run(&pool).await?;
    Ok(pool)
}

/// The migrations in `migrations/`, embedded in the binary.
pub static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations");

/// Whether `err` is a violation of a UNIQUE constraint (a name or serial already taken).
pub fn is_unique_violation(err: &sqlx::Error) -> bool {
    matches!(err, sqlx::Error::Database(e) if e.is_unique_violation())
}

/// A write transaction: `BEGIN IMMEDIATE` takes SQLite's write lock at the start, so a
/// transaction that reads before it writes waits its turn (busy timeout) instead of failing with
/// "database is locked" when another writer committed in between.
pub async fn begin(
    pool: &SqlitePool,
) -> Result<sqlx::Transaction<'static, sqlx::Sqlite>, sqlx::Error> {
    pool.begin_with("BEGIN IMMEDIATE").await
}
