//! Errors that reach a client.
//!
//! Which error type belongs where:
//! - [`ApiError`] is what every handler returns. Each variant has one HTTP status and renders as
//!   `application/problem+json` (RFC 9457). Client mistakes carry a detail written for the client
//!   (and the offending field when there is one); `Database` and `Internal` are logged here, once,
//!   and answered with a generic 500 that reveals nothing of the cause.
//! - `sqlx::Error` stays inside [`crate::db`] and becomes `ApiError::Database` through `?`.
//! - `anyhow::Error` is for startup and the command line; in a handler it means "our bug" (a
//!   panicked blocking task, a value that failed to serialise) and becomes `ApiError::Internal`.

use axum::{
    Json,
    extract::rejection::JsonRejection,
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

    /// The body could not be read as the expected JSON (400, or 422 for a wrong shape).
    #[error("{message}")]
    BadBody { status: StatusCode, message: String },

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
            Self::Validation { .. } | Self::Simulation(_) => StatusCode::UNPROCESSABLE_ENTITY,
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

impl From<JsonRejection> for ApiError {
    fn from(rejection: JsonRejection) -> Self {
        // axum's own texts name the JSON path of a wrong value and say nothing internal.
        Self::BadBody {
            status: match rejection {
                JsonRejection::JsonDataError(_) => StatusCode::UNPROCESSABLE_ENTITY,
                JsonRejection::MissingJsonContentType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
                _ => StatusCode::BAD_REQUEST,
            },
            message: rejection.body_text(),
        }
    }
}
