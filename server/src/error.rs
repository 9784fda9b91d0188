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
//! - A job request the queue refuses is a `jobs::JobRequestError` (the jobs know nothing of
//!   HTTP); its `From` impl, in `routes::jobs`, answers an invalid field as `Validation`, a
//!   missing row as `Missing`, a full queue as `TooMany` and the rest as a 500.
//! - A log the reader rejects becomes `ApiError::Log` (422 with the line, column and column name).
//! - Who may do what is decided by the extractors in [`crate::auth`]: `Unauthenticated` (401) and
//!   `Forbidden` (403).
//! - `anyhow::Error` is for startup and the command line; in a handler it means "our bug" (a
//!   panicked blocking task, a value that failed to serialise) and becomes `ApiError::Internal`.

use axum::{
    Json,
    http::{StatusCode, header},
    response::{IntoResponse, Response},
};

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

    /// No such resource (404): `what` names it (`pump 12`).
    #[error("{what} not found")]
    Missing { what: String },

    /// No valid session cookie or bearer token (401).
    #[error("{0}")]
    Unauthenticated(String),

    /// Authenticated, but the role may not do this (403).
    #[error("{0}")]
    Forbidden(String),

    /// The request conflicts with what is stored, e.g. a serial already taken (409).
    #[error("{message}")]
    Conflict {
        field: Option<String>,
        message: String,
    },

    /// An uploaded log the reader rejected (422), located in the file.
    #[error("{0}")]
    Log(pumpwatch_core::log::LogError),

    /// The body is larger than the upload limit (413).
    #[error("the body is larger than the {limit_bytes}-byte limit")]
    TooLarge { limit_bytes: usize },

    /// Too many requests of one kind: login attempts, queued jobs (429).
    #[error("{message}")]
    TooMany {
        message: String,
        retry_after_s: Option<u64>,
    },

    /// The request took longer than the server's request timeout, seconds (503).
    #[error("the request took longer than the server's limit of {0} s")]
    Timeout(f64),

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
            Self::NotFound | Self::Missing { .. } => StatusCode::NOT_FOUND,
            Self::Unauthenticated(_) => StatusCode::UNAUTHORIZED,
            Self::Forbidden(_) => StatusCode::FORBIDDEN,
            Self::Conflict { .. } => StatusCode::CONFLICT,
            Self::Log(_) => StatusCode::UNPROCESSABLE_ENTITY,
            Self::TooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            Self::TooMany { .. } => StatusCode::TOO_MANY_REQUESTS,
            Self::Timeout(_) => StatusCode::SERVICE_UNAVAILABLE,
            Self::Database(_) | Self::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

pub use pumpwatch_wire::Problem;

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let mut retry_after = None;
        let mut problem = Problem {
            kind: "about:blank".into(),
            status: status.as_u16(),
            ..Problem::default()
        };
        let message = self.to_string();
        let (title, detail, field) = match self {
            Self::Validation { field, message } => ("Invalid request", Some(message), Some(field)),
            Self::BadBody { message, .. } => ("Malformed request body", Some(message), None),
            Self::BodyShape { field, message } => {
                ("Malformed request body", Some(message), Some(field))
            }
            Self::Simulation(message) => ("Simulation failed", Some(message), None),
            Self::NotFound => ("Not found", None, None),
            Self::Missing { .. } => ("Not found", Some(message), None),
            Self::Unauthenticated(message) => ("Unauthenticated", Some(message), None),
            Self::Forbidden(message) => ("Forbidden", Some(message), None),
            Self::Conflict { field, message } => ("Conflict", Some(message), field),
            Self::Log(err) => {
                problem.line = err.line;
                problem.column = err.column;
                problem.column_name = err.column_name.clone();
                use pumpwatch_core::log::LogErrorKind;
                match &err.kind {
                    LogErrorKind::SeveralBlocks { blocks } => problem.blocks = blocks.clone(),
                    // The columns to map by name, when the header named none needed.
                    LogErrorKind::MissingChannel { header, .. }
                    | LogErrorKind::NoChannels { header } => {
                        problem.columns = header.file_columns.clone();
                    }
                    _ => {}
                }
                ("The log could not be read", Some(message), None)
            }
            Self::TooLarge { .. } => ("Payload too large", Some(message), None),
            Self::TooMany {
                message,
                retry_after_s,
            } => {
                retry_after = retry_after_s;
                ("Too many requests", Some(message), None)
            }
            Self::Timeout(_) => ("Request timed out", Some(message), None),
            Self::Database(err) => {
                tracing::error!(error = %err, "database error");
                ("Internal server error", None, None)
            }
            Self::Internal(err) => {
                tracing::error!(error = ?err, "internal error");
                ("Internal server error", None, None)
            }
        };
        problem.title = title.into();
        problem.detail = detail;
        problem.field = field;
        let mut response = (
            status,
            [(header::CONTENT_TYPE, "application/problem+json")],
            Json(problem),
        )
            .into_response();
        if let Some(seconds) = retry_after {
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, seconds.into());
        }
        response
    }
}

impl ApiError {
    /// A 404 naming what is missing (`pump 12`).
    pub fn missing(what: impl Into<String>) -> Self {
        Self::Missing { what: what.into() }
    }

    /// A 409 naming the field at fault.
    pub fn conflict(field: &str, message: impl Into<String>) -> Self {
        Self::Conflict {
            field: Some(field.to_owned()),
            message: message.into(),
        }
    }
}

impl From<pumpwatch_wire::jobs::FieldError> for ApiError {
    fn from(e: pumpwatch_wire::jobs::FieldError) -> Self {
        Self::validation(e.field, e.message)
    }
}

impl From<pumpwatch_core::log::LogError> for ApiError {
    fn from(err: pumpwatch_core::log::LogError) -> Self {
        Self::Log(err)
    }
}
