//! `blobs`: stored files by SHA-256. Writing the same bytes twice stores them once.

use super::{Conn, Db};

/// Store `bytes` under `sha256` (its hash, computed by the caller) if not already there.
pub async fn put(db: impl Into<Conn<'_>>, sha256: &str, bytes: &[u8]) -> Result<(), sqlx::Error> {
    let size = bytes.len() as i64;
    both!(db, |c| query!(
        "INSERT INTO blobs (sha256, size_bytes, content) VALUES ($1, $2, $3)
         ON CONFLICT (sha256) DO NOTHING",
        sha256,
        size,
        bytes
    )
    .execute(c)
    .await
    .map(drop))
}

pub async fn get(db: &Db, sha256: &str) -> Result<Option<Vec<u8>>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        "SELECT content FROM blobs WHERE sha256 = $1",
        sha256
    )
    .fetch_optional(c)
    .await)
}

/// The size of a stored file, without reading it.
pub async fn size(db: &Db, sha256: &str) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        "SELECT size_bytes FROM blobs WHERE sha256 = $1",
        sha256
    )
    .fetch_optional(c)
    .await)
}
