//! Errors that reach a client.
//!
//! Which error type belongs where:
//! - [`ApiError`] is what every handler returns. Each variant has one HTTP status and renders as
//!   `application/problem+json` (RFC 9457). Client mistakes carry a detail written for the client
//!   (and the offending field when there is one); `Database` and `Internal` are logged here, once,
//!   and answered with a generic 500 that reveals nothing of the cause.
//! - A body that cannot be read as the JSON a handler takes is answered by
//!   [`crate::routes::extract::JsonObject`] as `BadBody` (not JSON, wrong content type) or
//!   `BodyShape` (JSON of the wrong shape, with the JSON path as `field`).
//! - `sqlx::Error` stays inside [`crate::db`] and becomes `ApiError::Database` through `?`.
//! - `anyhow::Error` is for startup and the command line; in a handler it means "our bug" (a
//!   panicked blocking task, a value that failed to serialise) and becomes `ApiError::Internal`.

use axum::{
    Json,
    http::{StatusCode, header},
    response::{IntoResponse, Response},
};
use serde::Serialize;

/// An error answered to an API client.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ApiError {
    /// The body parsed, but a value is out of range or inconsistent (422).
    #[error("invalid `{field}`: {message}")]
    Validation { field: String, message: String },

    /// The body could not be read as JSON: not JSON (400), not declared JSON (415), too large
    /// (413), or not received.
    #[error("{message}")]
    BadBody { status: StatusCode, message: String },

    /// The body is JSON, but not of the expected shape (422): not an object, a member of the
    /// wrong type or unknown, a number out of range. `field` is the JSON path of the value at
    /// fault (`factors.r_slope`; `.` for the body itself).
    #[error("`{field}`: {message}")]
    BodyShape { field: String, message: String },

    /// Valid inputs that the model could not simulate, e.g. the solver gave up (422).
    #[error("simulation failed: {0}")]
    Simulation(String),

    /// No such API route (404).
    #[error("not found")]
    NotFound,

    /// The store failed (500, logged).
    #[error(transparent)]
    Database(#[from] sqlx::Error),

    /// Anything else that is our fault (500, logged).
    #[error(transparent)]
    Internal(#[from] anyhow::Error),
}

impl ApiError {
    /// A 422 naming the offending field (a JSON path such as `factors.r_slope`).
    pub fn validation(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Validation {
            field: field.into(),
            message: message.into(),
        }
    }

    pub fn status(&self) -> StatusCode {
        match self {
            Self::Validation { .. } | Self::BodyShape { .. } | Self::Simulation(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            Self::BadBody { status, .. } => *status,
            Self::NotFound => StatusCode::NOT_FOUND,
            Self::Database(_) | Self::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

/// The problem+json body.
#[derive(Debug, Serialize)]
pub struct Problem {
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub title: &'static str,
    pub status: u16,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
    /// The offending request field, when one is to blame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let (title, detail, field) = match self {
            Self::Validation { field, message } => ("Invalid request", Some(message), Some(field)),
            Self::BadBody { message, .. } => ("Malformed request body", Some(message), None),
            Self::BodyShape { field, message } => {
                ("Malformed request body", Some(message), Some(field))
            }
            Self::Simulation(message) => ("Simulation failed", Some(message), None),
            Self::NotFound => ("Not found", None, None),
            Self::Database(err) => {
                tracing::error!(error = %err, "database error");
                ("Internal server error", None, None)
            }
            Self::Internal(err) => {
                tracing::error!(error = ?err, "internal error");
                ("Internal server error", None, None)
            }
        };
        let problem = Problem {
            kind: "about:blank",
            title,
            status: status.as_u16(),
            detail,
            field,
        };
        (
            status,
            [(header::CONTENT_TYPE, "application/problem+json")],
            Json(problem),
        )
            .into_response()
    }
}
