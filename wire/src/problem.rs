//! The RFC 9457 problem every failed request answers with.

use serde::{Deserialize, Serialize};

/// A `application/problem+json` body.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Problem {
    #[serde(rename = "type", default)]
    pub kind: String,
    pub title: String,
    #[serde(default)]
    pub status: u16,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
    /// The offending request field, when one is to blame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// For a rejected log: the 1-based line of the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
    /// For a rejected log: the 1-based column (field) number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<usize>,
    /// For a rejected log: the column's header as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column_name: Option<String>,
    /// For a log of several blocks of rows and no `block` in the read options: the blocks, to
    /// choose one (`read_options: {"block": 2}`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub blocks: Vec<pumpwatch_core::log::LogBlock>,
    /// For a log whose header names no channel needed (or none at all): the file's columns,
    /// with the unit written for each and what its name says, to map them by name.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub columns: Vec<pumpwatch_core::log::FileColumn>,
}

impl Problem {
    /// A request that never reached the server, or whose answer could not be read.
    pub fn transport(detail: impl Into<String>) -> Self {
        Self {
            kind: "about:blank".into(),
            title: "Could not reach the server".into(),
            detail: Some(detail.into()),
            ..Self::default()
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.title)?;
        if let Some(field) = &self.field {
            write!(f, " ({field})")?;
        }
        if let Some(detail) = &self.detail {
            write!(f, ": {detail}")?;
        }
        match (self.line, self.column, &self.column_name) {
            (Some(l), Some(c), Some(name)) => write!(f, " (line {l}, column {c} \"{name}\")")?,
            (Some(l), Some(c), None) => write!(f, " (line {l}, column {c})")?,
            (Some(l), None, _) => write!(f, " (line {l})")?,
            _ => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problems_print_their_field_and_place() {
        let p: Problem = serde_json::from_str(
            r#"{"type":"about:blank","title":"Invalid request","status":422,
                "detail":"must be a number from 0.1 to 10, got -1","field":"factors.r_slope"}"#,
        )
        .unwrap();
        assert_eq!(
            p.to_string(),
            "Invalid request (factors.r_slope): must be a number from 0.1 to 10, got -1"
        );
        let log = Problem {
            title: "The log was rejected".into(),
            line: Some(12),
            column: Some(3),
            column_name: Some("Pcp [psi]".into()),
            ..Problem::default()
        };
        assert_eq!(
            log.to_string(),
            "The log was rejected (line 12, column 3 \"Pcp [psi]\")"
        );
    }
}
