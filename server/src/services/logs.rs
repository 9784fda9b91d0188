//! Reading an uploaded log on the CPU pool, its errors located for the client.

use axum::body::Bytes;
use pumpwatch_core::log::{Log, LogError, LogErrorKind, ReadOptions, read_log};

use crate::{error::ApiError, state::AppState};

/// Read `bytes` as a log on the CPU pool; a rejected log is a 422 with its location. A mapping
/// (or time column) that does not fit the file is the `read_options` field's fault, and the 422
/// names it.
pub async fn read_uploaded(
    state: &AppState,
    file_name: String,
    bytes: Bytes,
    options: ReadOptions,
) -> Result<Log, ApiError> {
    state
        .on_cpu(move || read_log(&file_name, &bytes, &options))
        .await?
        .map_err(log_error)
}

fn log_error(err: LogError) -> ApiError {
    if matches!(err.kind, LogErrorKind::BadMapping(_)) {
        ApiError::validation("read_options", err.to_string())
    } else {
        ApiError::from(err)
    }
}
