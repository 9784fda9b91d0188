//! `GET /healthz`: is the process up and can it reach its database?

use crate::db::Db;
use axum::{Json, extract::State, http::StatusCode};
use serde::Serialize;

#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Health {
    /// `ok`, or `unavailable` when a dependency fails.
    pub status: &'static str,
    /// The server's crate version.
    pub version: &'static str,
    /// `ok` or `error`.
    pub database: &'static str,
}

/// Is the process up, and can it reach its database?
#[utoipa::path(get, path = "/healthz", tag = "service",
    responses((status = 200, body = Health), (status = 503, body = Health)))]
pub async fn healthz(State(db): State<Db>) -> (StatusCode, Json<Health>) {
    let version = env!("CARGO_PKG_VERSION");
    match db.ping().await {
        Ok(_) => (
            StatusCode::OK,
            Json(Health {
                status: "ok",
                version,
                database: "ok",
            }),
        ),
        Err(err) => {
            tracing::warn!(error = %err, "health check: database unreachable");
            (
                StatusCode::SERVICE_UNAVAILABLE,
                Json(Health {
                    status: "unavailable",
                    version,
                    database: "error",
                }),
            )
        }
    }
}
