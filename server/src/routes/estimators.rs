//! `/api/estimators`: trained estimators — list, read (training config, training set, CV table,
//! calibration, training range, hash), download the artifact, import one.

use axum::{
    Json,
    body::Bytes,
    extract::State,
    http::{HeaderMap, StatusCode},
    response::Response,
};
use pumpwatch_core::estimator::{Artifact, StepEstimator};

use crate::{
    auth::{Authorized, Engineering, View},
    db::{self, estimators::EstimatorRow},
    error::{ApiError, Problem},
    pipeline,
    routes::{
        extract::{Path, Query},
        file_response,
    },
    state::AppState,
};

pub use pumpwatch_wire::estimators::{
    EstimatorDetail, EstimatorSummary, ModelFitSummary, NominalBranchSummary, PlateauSummary,
    SpreadSummary,
};

async fn summary(state: &AppState, row: EstimatorRow) -> Result<EstimatorSummary, ApiError> {
    let active_for = db::pump_types::list(&state.db)
        .await?
        .into_iter()
        .filter(|t| t.active_estimator_id == Some(row.id))
        .map(|t| t.id)
        .collect();
    Ok(EstimatorSummary {
        id: row.id,
        name: row.name,
        artifact_sha256: row.blob_sha256,
        content_hash: row.content_hash,
        dataset_id: row.dataset_id,
        calibrated_from_id: row.calibrated_from_id,
        method: row.method.parse().map_err(|e: String| {
            ApiError::Internal(anyhow::anyhow!("estimator {}: {e}", row.id))
        })?,
        signals: row.signals.split(',').map(str::to_owned).collect(),
        k: row.k,
        cv_rmse: row.cv_rmse,
        interval_half_width: row.interval_half_width,
        interval_half_width_narrowest: row.interval_half_width_narrowest,
        calibrated: row.calibrated != 0,
        fleet_min_pumps: row.spread_min_pumps.map(|n| n as usize),
        active_for,
        created_by: row.created_by,
        created_at: row.created_at,
    })
}

#[utoipa::path(get, path = "/estimators", tag = "estimators",
    responses((status = 200, body = Vec<EstimatorSummary>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
) -> Result<Json<Vec<EstimatorSummary>>, ApiError> {
    let mut out = Vec::new();
    for row in db::estimators::list(&state.db).await? {
        out.push(summary(&state, row).await?);
    }
    Ok(Json(out))
}

#[utoipa::path(get, path = "/estimators/{id}", tag = "estimators",
    params(("id" = i64, Path, description = "estimator id")),
    responses((status = 200, body = EstimatorDetail), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<EstimatorDetail>, ApiError> {
    let row = db::estimators::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("estimator {id}")))?;
    let est = pipeline::estimator(&state.db, &state.estimators, id).await?;
    let pca = est.pca();
    Ok(Json(EstimatorDetail {
        summary: summary(&state, row).await?,
        training: pca.map(|p| p.training.clone()),
        cv: pca.map(|p| p.cv.clone()),
        log_calibration: est.log_calibration().cloned(),
        spread_calibration: est.spread_calibration().map(|c| SpreadSummary {
            level: c.level,
            min_pumps: c.min_pumps,
            points: c.points.clone(),
            spreads: c.point_labels(),
            description: c.description.clone(),
        }),
        target_range: est.target_range(),
        grid: est.grid(),
        model_fit: match est.as_ref() {
            Artifact::ModelFit(m, _) => Some(ModelFitSummary {
                parameters: m
                    .config
                    .parameters
                    .iter()
                    .map(|p| p.parameter.label())
                    .collect(),
                signals: m
                    .config
                    .signals
                    .iter()
                    .map(|s| s.name().to_owned())
                    .collect(),
                max_iterations: m.config.max_iterations,
                simulated_interval: m.test_half_width,
            }),
            _ => None,
        },
        plateau: match est.as_ref() {
            Artifact::Plateau(p, _) => Some(PlateauSummary {
                line: p.line,
                interval_half_width: p.interval_half_width,
                interval_level: p.interval_level,
            }),
            _ => None,
        },
        nominal_branch: pca
            .and_then(|p| p.nominal.as_deref())
            .map(|b| NominalBranchSummary {
                samples: b.estimator.cv.samples,
                k: b.estimator.k,
                cv_rmse: b
                    .estimator
                    .cv
                    .at(b.estimator.k)
                    .map_or(f64::NAN, |p| p.rmse),
                interval_half_width: b.estimator.interval_half_width,
            }),
    }))
}

/// The artifact (the JSON `pumpwatch train` writes), byte for byte as stored.
#[utoipa::path(get, path = "/estimators/{id}/artifact", tag = "estimators",
    params(("id" = i64, Path, description = "estimator id")),
    responses((status = 200, content_type = "application/json", body = Object), (status = 404, body = Problem),
              (status = "4XX", body = Problem)))]
pub async fn artifact(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    let row = db::estimators::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("estimator {id}")))?;
    let bytes = db::blobs::get(&state.db, &row.blob_sha256)
        .await?
        .ok_or_else(|| ApiError::missing("the artifact"))?;
    let mut response = file_response(bytes, &format!("estimator-{id}.json"), &row.blob_sha256);
    // An artifact is JSON, as documented (file_response says octet-stream for logs).
    response.headers_mut().insert(
        axum::http::header::CONTENT_TYPE,
        axum::http::HeaderValue::from_static("application/json"),
    );
    Ok(response)
}

/// Import an artifact (the body is the JSON `pumpwatch train` or `calibrate` wrote), validated
/// as the command line validates it. `?name=` names it.
#[utoipa::path(post, path = "/estimators", tag = "estimators",
    request_body(content = Object, content_type = "application/json"),
    params(("name" = Option<String>, Query, description = "name shown in lists")),
    responses((status = 201, body = EstimatorSummary), (status = 422, body = Problem), (status = "4XX", body = Problem)))]
pub async fn import(
    State(state): State<AppState>,
    who: Authorized<Engineering>,
    Query(q): Query<ImportQuery>,
    _headers: HeaderMap,
    body: Bytes,
) -> Result<(StatusCode, Json<EstimatorSummary>), ApiError> {
    let text = std::str::from_utf8(&body).map_err(|_| ApiError::BadBody {
        status: StatusCode::BAD_REQUEST,
        message: "the artifact is not UTF-8 text".into(),
    })?;
    let est =
        Artifact::from_json(text).map_err(|e| ApiError::validation("artifact", e.to_string()))?;
    let name = q.name.unwrap_or_else(|| match est.pca() {
        Some(p) if est.method() == pumpwatch_core::estimator::Method::Pca => {
            format!("imported, k = {}", p.k)
        }
        _ => format!("imported {}", est.method().describe()),
    });
    let mut tx = state.db.begin().await?;
    let id =
        pipeline::store_estimator(&mut tx, &est, &name, None, None, Some(who.user_id())).await?;
    tx.commit().await?;
    let row = db::estimators::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("estimator"))?;
    Ok((StatusCode::CREATED, Json(summary(&state, row).await?)))
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportQuery {
    pub name: Option<String>,
}
