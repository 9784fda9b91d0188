//! `blobs`: stored files by SHA-256. Writing the same bytes twice stores them once.

use sqlx::{SqliteExecutor, SqlitePool};

/// Store `bytes` under `sha256` (its hash, computed by the caller) if not already there.
pub async fn put(
    db: impl SqliteExecutor<'_>,
    sha256: &str,
    bytes: &[u8],
) -> Result<(), sqlx::Error> {
    let size = bytes.len() as i64;
    sqlx::query!(
        "INSERT INTO blobs (sha256, size_bytes, content) VALUES (?1, ?2, ?3)
         ON CONFLICT (sha256) DO NOTHING",
        sha256,
        size,
        bytes
    )
    .execute(db)
    .await?;
    Ok(())
}

pub async fn get(pool: &SqlitePool, sha256: &str) -> Result<Option<Vec<u8>>, sqlx::Error> {
    sqlx::query_scalar!("SELECT content FROM blobs WHERE sha256 = ?1", sha256)
        .fetch_optional(pool)
        .await
}

/// The size of a stored file, without reading it.
pub async fn size(pool: &SqlitePool, sha256: &str) -> Result<Option<i64>, sqlx::Error> {
    sqlx::query_scalar!("SELECT size_bytes FROM blobs WHERE sha256 = ?1", sha256)
        .fetch_optional(pool)
        .await
}
