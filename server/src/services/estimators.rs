//! Estimators: storing a trained or imported artifact (its blob and its row), for the import
//! route and the training and calibration jobs alike.

use pumpwatch_core::estimator::{Artifact, StepEstimator as _};

use crate::{
    auth::secret,
    db::{self, Tx},
};

/// Store an estimator's artifact and its row (inside the caller's transaction).
pub async fn store(
    tx: &mut Tx,
    est: &Artifact,
    name: &str,
    dataset_id: Option<i64>,
    calibrated_from_id: Option<i64>,
    created_by: Option<i64>,
) -> Result<i64, sqlx::Error> {
    let json = est.to_json();
    let sha = secret::sha256_hex(json.as_bytes());
    db::blobs::put(&mut *tx, &sha, json.as_bytes()).await?;
    let signals: Vec<&str> = est.signals().iter().map(|s| s.name()).collect();
    let content_hash = est.content_hash();
    let (narrowest, widest) = est.stated_half_widths();
    let (k, cv_rmse) = match (est.pca(), est) {
        (Some(pca), _) => (pca.k, pca.cv.at(pca.k).map_or(f64::NAN, |p| p.rmse)),
        (None, Artifact::Plateau(p, _)) => (0, p.training_rmse.unwrap_or(f64::NAN)),
        (None, _) => (0, f64::NAN),
    };
    db::estimators::insert(
        &mut *tx,
        &db::estimators::NewEstimator {
            name,
            blob_sha256: &sha,
            content_hash: &content_hash,
            dataset_id,
            calibrated_from_id,
            signals: &signals.join(","),
            k: k as i64,
            cv_rmse,
            interval_half_width: widest,
            interval_half_width_narrowest: (narrowest < widest).then_some(narrowest),
            calibrated: est.log_calibration().is_some(),
            created_by,
            method: est.method().name(),
            spread_min_pumps: est.spread_calibration().map(|c| c.min_pumps as i64),
        },
    )
    .await
}
