//! HTTP handlers, one module per resource, and the extractors they share.

pub mod extract;
pub mod health;
pub mod simulate;

use crate::error::ApiError;

/// Fallback for unknown `/api/...` paths: a problem+json 404 rather than the frontend page.
pub async fn api_not_found() -> ApiError {
    ApiError::NotFound
}
