//! Reading an upload: the multipart form of a log (the file and its metadata), the read options
//! as the command line takes them, and what the reader made of a log.

use std::collections::HashMap;

use axum::{
    body::Bytes,
    extract::{
        Multipart,
        multipart::{MultipartError, MultipartRejection},
    },
    http::StatusCode,
};
use pumpwatch_core::log::{ColumnMapping, ReadOptions};

use crate::{
    error::ApiError,
    routes::{bench_profiles, extract},
    state::AppState,
};

pub use pumpwatch_wire::profiles::BenchProfile;

pub use pumpwatch_wire::step_tests::{ChannelRead, LogSummary};

/// The multipart form: one file part, the rest text fields.
#[derive(Debug)]
pub struct UploadForm {
    pub file_name: String,
    pub bytes: Bytes,
    fields: HashMap<String, String>,
}

/// The form parts a log upload understands (documented in the OpenAPI schemas).
const KNOWN: [&str; 12] = [
    "file",
    "serial",
    "pump_id",
    "tested_at",
    "operator",
    "oil_temperature_c",
    "speed_rpm",
    "read_options",
    "sample_rate_hz",
    "cutoff_hz",
    "filter_order",
    "estimator_id",
];

fn multipart_error(err: MultipartError, limit: usize) -> ApiError {
    if err.status() == StatusCode::PAYLOAD_TOO_LARGE {
        ApiError::TooLarge { limit_bytes: limit }
    } else {
        ApiError::BadBody {
            status: StatusCode::BAD_REQUEST,
            message: format!("the multipart form cannot be read: {}", err.body_text()),
        }
    }
}

impl UploadForm {
    /// Read the form (a body that is not one is a 415); `limit` is the upload limit, for the 413.
    pub async fn read(
        multipart: Result<Multipart, MultipartRejection>,
        limit: usize,
    ) -> Result<Self, ApiError> {
        Self::read_with(multipart, limit, &[]).await
    }

    /// [`Self::read`], also accepting the text fields `extra` (a route's own, e.g. the
    /// inspection's `points`).
    pub async fn read_with(
        multipart: Result<Multipart, MultipartRejection>,
        limit: usize,
        extra: &[&str],
    ) -> Result<Self, ApiError> {
        let mut multipart = extract::multipart(multipart)?;
        let mut file = None;
        let mut fields = HashMap::new();
        while let Some(field) = multipart
            .next_field()
            .await
            .map_err(|e| multipart_error(e, limit))?
        {
            let name = field.name().unwrap_or_default().to_owned();
            if !KNOWN.contains(&name.as_str()) && !extra.contains(&name.as_str()) {
                let expected: Vec<&str> = KNOWN.iter().chain(extra).copied().collect();
                return Err(ApiError::validation(
                    name.clone(),
                    format!("unknown form field; expected {}", expected.join(", ")),
                ));
            }
            if name == "file" {
                let file_name = field
                    .file_name()
                    .filter(|n| !n.is_empty())
                    .unwrap_or("upload.csv")
                    .to_owned();
                let bytes = field.bytes().await.map_err(|e| multipart_error(e, limit))?;
                file = Some((file_name, bytes));
            } else {
                let text = field.text().await.map_err(|e| multipart_error(e, limit))?;
                if text.contains('\0') {
                    return Err(ApiError::validation(name, super::extract::NUL_MESSAGE));
                }
                fields.insert(name, text);
            }
        }
        let (file_name, bytes) =
            file.ok_or_else(|| ApiError::validation("file", "the form has no `file` part"))?;
        // Keep only the last path component of what the browser sent.
        let file_name = file_name
            .rsplit(['/', '\\'])
            .next()
            .unwrap_or("upload.csv")
            .chars()
            .filter(|c| !c.is_control())
            .take(200)
            .collect();
        Ok(Self {
            file_name,
            bytes,
            fields,
        })
    }

    /// A text field, trimmed; `None` when absent or empty.
    pub fn text(&self, name: &str) -> Option<&str> {
        self.fields
            .get(name)
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
    }

    /// When the test was run: the `tested_at` field (RFC 3339), as stored; now when absent.
    pub fn tested_at(&self) -> Result<String, ApiError> {
        use crate::domain::time;
        Ok(match self.text("tested_at") {
            Some(t) => time::to_text(
                time::parse_instant(t).map_err(|m| ApiError::validation("tested_at", m))?,
            ),
            None => time::now_text(),
        })
    }

    /// A number field, finite and positive.
    pub fn positive(&self, name: &str, unit: &str) -> Result<Option<f64>, ApiError> {
        self.text(name)
            .map(|t| match t.parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
                _ => Err(ApiError::validation(
                    name,
                    format!("must be a positive number in {unit}, got {t:?}"),
                )),
            })
            .transpose()
    }

    /// A finite number field.
    pub fn number(
        &self,
        name: &str,
        unit: &str,
        range: (f64, f64),
    ) -> Result<Option<f64>, ApiError> {
        self.text(name)
            .map(|t| match t.parse::<f64>() {
                Ok(v) if v.is_finite() && v >= range.0 && v <= range.1 => Ok(v),
                _ => Err(ApiError::validation(
                    name,
                    format!(
                        "must be a number from {} to {} {unit}, got {t:?}",
                        range.0, range.1
                    ),
                )),
            })
            .transpose()
    }

    pub fn integer(&self, name: &str) -> Result<Option<i64>, ApiError> {
        self.text(name)
            .map(|t| {
                t.parse::<i64>().map_err(|_| {
                    ApiError::validation(name, format!("must be an integer, got {t:?}"))
                })
            })
            .transpose()
    }

    /// The read options: the `read_options` field (a JSON list of column mappings, or an object
    /// of read options, as `--mapping` takes them) and `sample_rate_hz`.
    pub fn read_options(&self) -> Result<ReadOptions, ApiError> {
        let mut options = match self.text("read_options") {
            None => ReadOptions::default(),
            Some(text) => parse_read_options(text)?,
        };
        if let Some(rate) = self.positive("sample_rate_hz", "Hz")? {
            options.sample_rate_hz = Some(rate);
        }
        Ok(options)
    }
}

/// The form parts that name a bench profile: `profile` (its id) and `block` (a block of the
/// file other than the profile's).
pub const PROFILE_FIELDS: [&str; 2] = ["profile", "block"];

impl UploadForm {
    /// The read options and the bench profile they come from: `profile` gives them (and `block`
    /// another block than the profile's), or `read_options` does, as before; not both.
    pub async fn profiled_read_options(
        &self,
        state: &AppState,
    ) -> Result<(ReadOptions, Option<BenchProfile>), ApiError> {
        let Some(field) = self.text("profile") else {
            let mut options = self.read_options()?;
            if let Some(block) = self.block()? {
                options.block = Some(block);
            }
            return Ok((options, None));
        };
        if self.text("read_options").is_some() {
            return Err(ApiError::validation(
                "read_options",
                "give the read options or a bench profile (`profile`), not both: edit the \
                 profile to change how its files are read",
            ));
        }
        let profile = bench_profiles::for_upload(state, field).await?;
        let mut options = profile.profile.read_options.clone();
        if let Some(rate) = self.positive("sample_rate_hz", "Hz")? {
            options.sample_rate_hz = Some(rate);
        }
        if let Some(block) = self.block()? {
            options.block = Some(block);
        }
        Ok((options, Some(profile)))
    }

    /// `block`: a 1-based block of a file of several.
    fn block(&self) -> Result<Option<usize>, ApiError> {
        self.integer("block")?
            .map(|b| {
                usize::try_from(b)
                    .ok()
                    .filter(|&b| b >= 1)
                    .ok_or_else(|| ApiError::validation("block", "blocks are numbered from 1"))
            })
            .transpose()
    }
}

/// `read_options`: a list of column mappings, or an object of read options; errors name the
/// JSON path inside the field (`read_options[0].channel`).
pub fn parse_read_options(text: &str) -> Result<ReadOptions, ApiError> {
    let located = |err: serde_path_to_error::Error<serde_json::Error>| {
        let path = err.path().to_string();
        let field = if path == "." {
            "read_options".to_owned()
        } else if path.starts_with('[') {
            format!("read_options{path}")
        } else {
            format!("read_options.{path}")
        };
        ApiError::validation(field, err.inner().to_string())
    };
    if text.trim_start().starts_with('[') {
        let mut de = serde_json::Deserializer::from_str(text);
        let mapping: Vec<ColumnMapping> =
            serde_path_to_error::deserialize(&mut de).map_err(located)?;
        Ok(ReadOptions {
            mapping,
            ..ReadOptions::default()
        })
    } else {
        let mut de = serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(&mut de).map_err(located)
    }
}

/// A pump that takes new tests: not archived (refused on the form's `serial`).
pub fn open_for_tests(pump: &crate::db::pumps::PumpRow) -> Result<(), ApiError> {
    match pump.archived_at {
        Some(_) => Err(ApiError::validation(
            "serial",
            format!(
                "pump {} is archived: restore it before adding tests",
                pump.serial
            ),
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_options_errors_name_their_path() {
        let err = parse_read_options(r#"[{"column": 1, "channel": "pressure"}]"#).unwrap_err();
        match err {
            ApiError::Validation { field, message } => {
                assert_eq!(field, "read_options[0].channel");
                assert!(message.contains("unknown variant"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        let err = parse_read_options(r#"{"time_colum": "ignore"}"#).unwrap_err();
        assert!(
            matches!(err, ApiError::Validation { ref field, .. } if field == "read_options.time_colum"),
            "{err:?}"
        );
        let ok = parse_read_options(r#"{"sample_rate_hz": 1000}"#).unwrap();
        assert_eq!(ok.sample_rate_hz, Some(1000.0));
    }
}
