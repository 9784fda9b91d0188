//! Request extractors shared by the handlers.
//!
//! [`JsonObject`] is axum's `Json` with errors a client can act on: a body that is not JSON is a
//! 400; JSON that is not an object, a member of the wrong type, an unknown member, or a number
//! out of range (`1e400`) is a 422 whose `field` is the JSON path of the value at fault
//! (`factors.r_slope`; `.` for the body itself). Objects are the only form a struct is read
//! from, at any depth: serde would also take `[]` or `[1.2, 300]` for one, member by position.
//!
//! [`Path`], [`Query`] and [`multipart`] are axum's extractors with their rejections answered as
//! problem+json like every other error (axum's own are plain text): a path or query value that
//! does not parse is a 422 naming it, a body that is not `multipart/form-data` a 415.

use axum::{
    body::Bytes,
    extract::{
        FromRequest, FromRequestParts, Multipart, Request,
        multipart::MultipartRejection,
        path::ErrorKind,
        rejection::{PathRejection, QueryRejection},
    },
    http::{HeaderMap, StatusCode, header, request::Parts},
};
use serde::de::{DeserializeOwned, IgnoredAny};

use crate::error::ApiError;

/// A JSON object body read into `T`.
#[derive(Debug, Clone, Copy, Default)]
pub struct JsonObject<T>(pub T);

impl<S, T> FromRequest<S> for JsonObject<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        if !json_content_type(req.headers()) {
            return Err(ApiError::BadBody {
                status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
                message: "expected a body with `Content-Type: application/json`".into(),
            });
        }
        let bytes =
            Bytes::from_request(req, state)
                .await
                .map_err(|rejection| ApiError::BadBody {
                    status: rejection.status(),
                    message: rejection.body_text(),
                })?;
        parse_object(&bytes).map(Self)
    }
}

/// axum's `Path`, rejecting with a 422 that names the parameter.
#[derive(Debug, Clone, Copy, Default)]
pub struct Path<T>(pub T);

impl<S, T> FromRequestParts<S> for Path<T>
where
    S: Send + Sync,
    T: DeserializeOwned + Send,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        match axum::extract::Path::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Path(value)) => Ok(Self(value)),
            Err(PathRejection::FailedToDeserializePathParams(e)) => {
                let field = match e.kind() {
                    ErrorKind::ParseErrorAtKey { key, .. }
                    | ErrorKind::DeserializeError { key, .. }
                    | ErrorKind::InvalidUtf8InPathParam { key } => key.clone(),
                    // A lone parameter: every route's is `{id}`.
                    _ => "id".to_owned(),
                };
                if e.status() == StatusCode::BAD_REQUEST {
                    Err(ApiError::validation(field, e.body_text()))
                } else {
                    Err(ApiError::Internal(anyhow::anyhow!("{}", e.body_text())))
                }
            }
            Err(other) => Err(ApiError::Internal(anyhow::anyhow!("{}", other.body_text()))),
        }
    }
}

/// axum's `Query`, rejecting with a 422 that names the parameter when serde does.
#[derive(Debug, Clone, Copy, Default)]
pub struct Query<T>(pub T);

impl<S, T> FromRequestParts<S> for Query<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        if let Some(name) = parts.uri.query().and_then(nul_query_parameter) {
            return Err(ApiError::validation(name, NUL_MESSAGE));
        }
        match axum::extract::Query::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Query(value)) => Ok(Self(value)),
            Err(rejection) => Err(query_error(&rejection)),
        }
    }
}

/// Why text with U+0000 is refused: PostgreSQL's text cannot hold it, and no name, note or
/// site needs it, so both stores refuse it alike, at the edge, naming the field.
pub const NUL_MESSAGE: &str = "text may not contain the NUL character (U+0000)";

/// The name of the first query parameter whose name or value holds an encoded NUL (`%00`).
fn nul_query_parameter(query: &str) -> Option<String> {
    query.split('&').find_map(|pair| {
        if !pair.contains("%00") {
            return None;
        }
        let name = pair.split_once('=').map_or(pair, |(name, _)| name);
        Some(name.replace("%00", "").chars().take(100).collect())
    })
}

/// The JSON path (`limits.warning`, `items[2]`, `.` for the body) of the first string or member
/// name in `value` that holds U+0000.
fn nul_json_path(value: &serde_json::Value) -> Option<String> {
    fn walk(value: &serde_json::Value, path: &mut Vec<String>) -> bool {
        match value {
            serde_json::Value::String(s) => s.contains('\0'),
            serde_json::Value::Array(items) => items.iter().enumerate().any(|(i, item)| {
                path.push(format!("[{i}]"));
                let found = walk(item, path);
                if !found {
                    path.pop();
                }
                found
            }),
            serde_json::Value::Object(members) => members.iter().any(|(name, item)| {
                path.push(name.replace('\0', ""));
                let found = name.contains('\0') || walk(item, path);
                if !found {
                    path.pop();
                }
                found
            }),
            _ => false,
        }
    }
    let mut path = Vec::new();
    if !walk(value, &mut path) {
        return None;
    }
    let mut joined = String::new();
    for part in &path {
        if !joined.is_empty() && !part.starts_with('[') {
            joined.push('.');
        }
        joined.push_str(part);
    }
    Some(if joined.is_empty() {
        ".".into()
    } else {
        joined
    })
}

fn query_error(rejection: &QueryRejection) -> ApiError {
    let message = rejection.body_text();
    let inner = message
        .strip_prefix("Failed to deserialize query string: ")
        .unwrap_or(&message);
    // serde names the parameter of a missing or unknown one (missing field `pump_id`).
    let field = inner
        .split_once("field `")
        .and_then(|(_, rest)| rest.split_once('`'))
        .map_or("query", |(name, _)| name);
    ApiError::validation(field, format!("in the query string: {inner}"))
}

/// The multipart form of an upload, or a 415 (problem+json) for a body that is not one.
pub fn multipart(form: Result<Multipart, MultipartRejection>) -> Result<Multipart, ApiError> {
    form.map_err(|rejection| ApiError::BadBody {
        status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
        message: format!(
            "expected a multipart/form-data body (the file and its fields): {}",
            rejection.body_text()
        ),
    })
}

/// `application/json`, or another `application/…+json` type, with any parameters.
fn json_content_type(headers: &HeaderMap) -> bool {
    let Some(Ok(value)) = headers.get(header::CONTENT_TYPE).map(|v| v.to_str()) else {
        return false;
    };
    let essence = value.split(';').next().unwrap_or_default().trim();
    let Some((kind, subtype)) = essence.split_once('/') else {
        return false;
    };
    kind.eq_ignore_ascii_case("application")
        && (subtype.eq_ignore_ascii_case("json") || subtype.to_ascii_lowercase().ends_with("+json"))
}

/// Read a JSON object into `T`; errors as described in the module docs.
pub fn parse_object<T: DeserializeOwned>(body: &[u8]) -> Result<T, ApiError> {
    // Syntax first, without the values (so `1e400` is well-formed JSON here, as RFC 8259 says).
    serde_json::from_slice::<IgnoredAny>(body).map_err(|err| ApiError::BadBody {
        status: StatusCode::BAD_REQUEST,
        message: format!("the body is not JSON: {err}"),
    })?;
    // JSON writes U+0000 only as the escape `\u0000`: look closer only when that is there.
    if body.windows(6).any(|w| w == br"\u0000")
        && let Ok(value) = serde_json::from_slice::<serde_json::Value>(body)
        && let Some(field) = nul_json_path(&value)
    {
        return Err(ApiError::validation(field, NUL_MESSAGE));
    }
    let mut json = serde_json::Deserializer::from_slice(body);
    let mut track = serde_path_to_error::Track::new();
    let result = object(serde_path_to_error::Deserializer::new(
        &mut json, &mut track,
    ));
    result.map_err(|err| ApiError::BodyShape {
        field: track.path().to_string(),
        message: err.to_string(),
    })
}

pub use pumpwatch_wire::de::object;

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        #[serde(default)]
        x: f64,
    }

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Body {
        #[serde(default = "default_inner", deserialize_with = "object")]
        inner: Inner,
        #[serde(default)]
        n: usize,
    }

    fn default_inner() -> Inner {
        Inner { x: 1.0 }
    }

    /// (status, field, message) of a rejected body.
    fn rejected(body: &str) -> (StatusCode, Option<String>, String) {
        let err = parse_object::<Body>(body.as_bytes()).expect_err(body);
        let status = err.status();
        match err {
            ApiError::BodyShape { field, message } => (status, Some(field), message),
            ApiError::BadBody { message, .. } => (status, None, message),
            other => panic!("{body}: unexpected {other:?}"),
        }
    }

    #[test]
    fn nul_in_text_is_refused_naming_the_field() {
        #[derive(Debug, Deserialize)]
        struct Note {
            #[allow(dead_code)]
            note: Option<String>,
            #[allow(dead_code)]
            #[serde(default)]
            tags: Vec<String>,
        }
        for (body, field) in [
            (r#"{"note": "a\u0000b"}"#, "note"),
            (r#"{"note": "ok", "tags": ["x", "\u0000"]}"#, "tags[1]"),
        ] {
            match parse_object::<Note>(body.as_bytes()) {
                Err(ApiError::Validation { field: f, message }) => {
                    assert_eq!(f, field, "{body}");
                    assert_eq!(message, NUL_MESSAGE);
                }
                other => panic!("{body}: {other:?}"),
            }
        }
        // An escaped backslash before `u0000` is not a NUL.
        assert!(parse_object::<Note>(br#"{"note": "a\\u0000"}"#).is_ok());
        assert_eq!(nul_query_parameter("a=1&site=x%00y"), Some("site".into()));
        assert_eq!(nul_query_parameter("a=1&site=x"), None);
    }

    #[test]
    fn objects_are_read() {
        let body = parse_object::<Body>(br#"{"inner": {"x": 2.5}, "n": 3}"#).unwrap();
        assert_eq!(
            body,
            Body {
                inner: Inner { x: 2.5 },
                n: 3
            }
        );
        let defaults = parse_object::<Body>(b" {} ").unwrap();
        assert_eq!(
            defaults,
            Body {
                inner: Inner { x: 1.0 },
                n: 0
            }
        );
    }

    #[test]
    fn wrong_values_are_422_at_their_json_path() {
        for (body, field, mentions) in [
            (r#"{"n": -1}"#, "n", "invalid value: integer `-1`"),
            (r#"{"n": "many"}"#, "n", "invalid type: string"),
            (
                r#"{"inner": {"x": 1e400}}"#,
                "inner.x",
                "number out of range",
            ),
            (r#"{"inner": {"y": 1}}"#, "inner.y", "unknown field `y`"),
            (r#"{"inner": 5}"#, "inner", "expected a JSON object"),
        ] {
            let (status, got, message) = rejected(body);
            assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
            assert_eq!(got.as_deref(), Some(field), "{body}");
            assert!(message.contains(mentions), "{body}: {message}");
        }
    }

    #[test]
    fn structs_are_not_read_from_arrays_at_any_depth() {
        for (body, field) in [
            ("[]", "."),
            ("[{}, 3]", "."),
            (r#"{"inner": []}"#, "inner"),
            (r#"{"inner": [2.5]}"#, "inner"),
            ("null", "."),
            ("3", "."),
        ] {
            let (status, got, message) = rejected(body);
            assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
            assert_eq!(got.as_deref(), Some(field), "{body}");
            assert!(
                message.contains("expected a JSON object"),
                "{body}: {message}"
            );
        }
    }

    #[test]
    fn what_is_not_json_is_400() {
        for body in ["", "{\"n\": ", "{\"n\": 1} x", "nope", "{'n': 1}"] {
            let (status, field, message) = rejected(body);
            assert_eq!(status, StatusCode::BAD_REQUEST, "{body:?}");
            assert_eq!(field, None, "{body:?}");
            assert!(message.starts_with("the body is not JSON"), "{message}");
        }
    }

    #[test]
    fn json_content_types() {
        for (value, json) in [
            ("application/json", true),
            ("application/json; charset=utf-8", true),
            ("Application/JSON", true),
            ("application/problem+json", true),
            ("text/json", false),
            ("text/plain", false),
            ("application/jsonx", false),
            ("json", false),
        ] {
            let mut headers = HeaderMap::new();
            headers.insert(header::CONTENT_TYPE, value.parse().unwrap());
            assert_eq!(json_content_type(&headers), json, "{value}");
        }
        assert!(!json_content_type(&HeaderMap::new()));
    }
}
