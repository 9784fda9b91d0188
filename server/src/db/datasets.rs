//! `datasets`: Monte Carlo training sets (the `Dataset` JSON lives in `blobs`).

use super::{Conn, Db};

pub use pumpwatch_wire::estimators::Dataset as DatasetRow;

#[derive(Debug)]
pub struct NewDataset<'a> {
    pub name: &'a str,
    pub blob_sha256: &'a str,
    pub samples: i64,
    pub failures: i64,
    pub config_json: &'a str,
    pub created_by: Option<i64>,
}

pub async fn insert(db: impl Into<Conn<'_>>, d: &NewDataset<'_>) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO datasets (name, blob_sha256, samples, failures, config_json, created_by)
           VALUES ($1, $2, $3, $4, $5, $6) RETURNING id AS "id!""#,
        d.name,
        d.blob_sha256,
        d.samples,
        d.failures,
        d.config_json,
        d.created_by
    )
    .fetch_one(c)
    .await)
}

#[derive(Debug)]
struct Row {
    id: i64,
    name: String,
    blob_sha256: String,
    samples: i64,
    failures: i64,
    config_json: String,
    created_by: Option<i64>,
    created_at: String,
}

impl From<Row> for DatasetRow {
    fn from(r: Row) -> Self {
        Self {
            id: r.id,
            name: r.name,
            blob_sha256: r.blob_sha256,
            samples: r.samples,
            failures: r.failures,
            config: serde_json::from_str(&r.config_json).unwrap_or_default(),
            created_by: r.created_by,
            created_at: r.created_at,
        }
    }
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<DatasetRow>, sqlx::Error> {
    let row = both!(db, |c| query_as!(
        Row,
        "SELECT id, name, blob_sha256, samples, failures, config_json, created_by, created_at
         FROM datasets WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await?);
    Ok(row.map(Into::into))
}

pub async fn list(db: &Db) -> Result<Vec<DatasetRow>, sqlx::Error> {
    let rows = both!(db, |c| query_as!(
        Row,
        "SELECT id, name, blob_sha256, samples, failures, config_json, created_by, created_at
         FROM datasets ORDER BY id DESC"
    )
    .fetch_all(c)
    .await?);
    Ok(rows.into_iter().map(Into::into).collect())
}
