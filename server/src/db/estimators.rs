//! `estimators`: trained estimators (the artifact JSON lives in `blobs`).

use super::{Conn, Db};

#[derive(Debug, Clone)]
pub struct EstimatorRow {
    pub id: i64,
    pub name: String,
    pub blob_sha256: String,
    pub content_hash: String,
    pub dataset_id: Option<i64>,
    pub calibrated_from_id: Option<i64>,
    pub signals: String,
    pub k: i64,
    pub cv_rmse: f64,
    /// The widest half-width of a test's interval it states, –.
    pub interval_half_width: f64,
    /// The narrowest, when it states more than one (local experts), –.
    pub interval_half_width_narrowest: Option<f64>,
    pub calibrated: i64,
    pub created_by: Option<i64>,
    pub created_at: String,
    /// Which estimator the artifact holds (core `estimator::Method`'s name).
    pub method: String,
    /// With intervals by the fleet: the fewest pumps that set them.
    pub spread_min_pumps: Option<i64>,
}

#[derive(Debug)]
pub struct NewEstimator<'a> {
    pub name: &'a str,
    pub blob_sha256: &'a str,
    pub content_hash: &'a str,
    pub dataset_id: Option<i64>,
    pub calibrated_from_id: Option<i64>,
    pub signals: &'a str,
    pub k: i64,
    pub cv_rmse: f64,
    pub interval_half_width: f64,
    pub interval_half_width_narrowest: Option<f64>,
    pub calibrated: bool,
    pub created_by: Option<i64>,
    pub method: &'a str,
    pub spread_min_pumps: Option<i64>,
}

pub async fn insert(db: impl Into<Conn<'_>>, e: &NewEstimator<'_>) -> Result<i64, sqlx::Error> {
    let calibrated = i64::from(e.calibrated);
    both!(db, |c| query_scalar!(
        r#"INSERT INTO estimators (name, blob_sha256, content_hash, dataset_id,
               calibrated_from_id, signals, k, cv_rmse, interval_half_width,
               interval_half_width_narrowest, calibrated, created_by, method, spread_min_pumps)
           VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14)
           RETURNING id AS "id!""#,
        e.name,
        e.blob_sha256,
        e.content_hash,
        e.dataset_id,
        e.calibrated_from_id,
        e.signals,
        e.k,
        e.cv_rmse,
        e.interval_half_width,
        e.interval_half_width_narrowest,
        calibrated,
        e.created_by,
        e.method,
        e.spread_min_pumps
    )
    .fetch_one(c)
    .await)
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<EstimatorRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        EstimatorRow,
        "SELECT id, name, blob_sha256, content_hash, dataset_id, calibrated_from_id, signals,
                k, cv_rmse, interval_half_width, interval_half_width_narrowest, calibrated,
                created_by, created_at, method, spread_min_pumps
         FROM estimators WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await)
}

pub async fn list(db: &Db) -> Result<Vec<EstimatorRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        EstimatorRow,
        "SELECT id, name, blob_sha256, content_hash, dataset_id, calibrated_from_id, signals,
                k, cv_rmse, interval_half_width, interval_half_width_narrowest, calibrated,
                created_by, created_at, method, spread_min_pumps
         FROM estimators ORDER BY id DESC"
    )
    .fetch_all(c)
    .await)
}
