//! Pump serial numbers.

use serde::{Deserialize, Serialize};

/// A pump's serial number: 1–64 characters of letters, digits and `-_./#`, no spaces at the ends.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Serial(String);

impl Serial {
    /// The longest serial, characters.
    pub const MAX_CHARS: usize = 64;

    pub fn parse(text: &str) -> Result<Self, String> {
        // The length as sent, as the OpenAPI document's `maxLength` states it.
        if text.chars().count() > Self::MAX_CHARS {
            return Err(format!(
                "must be at most 64 characters (got {})",
                text.chars().count()
            ));
        }
        let text = text.trim();
        if text.is_empty() {
            return Err("must not be empty".into());
        }
        if let Some(c) = text
            .chars()
            .find(|c| !(c.is_alphanumeric() || "-_./# ".contains(*c)))
        {
            return Err(format!(
                "may hold letters, digits, spaces and - _ . / # only (found {c:?})"
            ));
        }
        Ok(Self(text.to_owned()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl TryFrom<String> for Serial {
    type Error = String;

    fn try_from(text: String) -> Result<Self, String> {
        Self::parse(&text)
    }
}

impl From<Serial> for String {
    fn from(serial: Serial) -> String {
        serial.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serials_are_trimmed_and_checked() {
        assert_eq!(
            Serial::parse(" PV-140/0012 ").unwrap().as_str(),
            "PV-140/0012"
        );
        assert!(Serial::parse("").unwrap_err().contains("empty"));
        assert!(Serial::parse("a;b").unwrap_err().contains("';'"));
        assert!(Serial::parse(&"x".repeat(65)).unwrap_err().contains("64"));
    }
}
