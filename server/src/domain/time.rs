//! Instants as the store writes them: UTC text with milliseconds (`2026-12-15T05:50:00.123Z`),
//! which sorts as it reads; and what clients may send (RFC 3339 with any offset, or a date).

use chrono::{DateTime, NaiveDate, NaiveDateTime, SecondsFormat, TimeZone, Utc};

/// Now, in the store's format.
pub fn now_text() -> String {
    to_text(Utc::now())
}

/// Now, in Unix milliseconds (job leases).
pub fn now_ms() -> i64 {
    Utc::now().timestamp_millis()
}

/// `t` in the store's format.
pub fn to_text(t: DateTime<Utc>) -> String {
    t.to_rfc3339_opts(SecondsFormat::Millis, true)
}

/// Unix seconds (fractional) as stored text; `None` outside chrono's range.
pub fn from_unix_s(t_s: f64) -> Option<String> {
    if !t_s.is_finite() {
        return None;
    }
    let ms = (t_s * 1000.0).round();
    if ms.abs() > 8.0e15 {
        return None;
    }
    Utc.timestamp_millis_opt(ms as i64).single().map(to_text)
}

/// Unix seconds of a stored instant.
pub fn unix_s(text: &str) -> Option<f64> {
    DateTime::parse_from_rfc3339(text)
        .ok()
        .map(|t| t.timestamp_millis() as f64 / 1000.0)
}

/// What a client may send for an instant: RFC 3339 (`2026-03-01T08:15:00+01:00`), a date and
/// time without offset (read as UTC), or a date (midnight UTC).
pub fn parse_instant(text: &str) -> Result<DateTime<Utc>, String> {
    let text = text.trim();
    if let Ok(t) = DateTime::parse_from_rfc3339(text) {
        return Ok(t.with_timezone(&Utc));
    }
    for format in [
        "%Y-%m-%dT%H:%M:%S%.f",
        "%Y-%m-%d %H:%M:%S%.f",
        "%Y-%m-%dT%H:%M",
    ] {
        if let Ok(t) = NaiveDateTime::parse_from_str(text, format) {
            return Ok(t.and_utc());
        }
    }
    if let Ok(d) = NaiveDate::parse_from_str(text, "%Y-%m-%d") {
        return Ok(d.and_hms_opt(0, 0, 0).expect("midnight").and_utc());
    }
    Err(format!(
        "expected an RFC 3339 time such as 2026-03-01T08:15:00Z (or a date, 2026-03-01), got {text:?}"
    ))
}

/// A date as a client may send it (`2024-05-01`).
pub fn parse_date(text: &str) -> Result<NaiveDate, String> {
    NaiveDate::parse_from_str(text.trim(), "%Y-%m-%d")
        .map_err(|_| format!("expected a date such as 2024-05-01, got {text:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instants_in_every_accepted_form() {
        for (text, stored) in [
            ("2026-03-01T08:15:00+01:00", "2026-03-01T07:15:00.000Z"),
            ("2026-03-01T08:15:00.5Z", "2026-03-01T08:15:00.500Z"),
            ("2026-03-01T08:15:00", "2026-03-01T08:15:00.000Z"),
            ("2026-03-01 08:15:00", "2026-03-01T08:15:00.000Z"),
            ("2026-03-01", "2026-03-01T00:00:00.000Z"),
        ] {
            assert_eq!(to_text(parse_instant(text).unwrap()), stored, "{text}");
        }
        assert!(parse_instant("yesterday").unwrap_err().contains("RFC 3339"));
        assert!(parse_instant("2026-02-30").is_err());
    }

    #[test]
    fn unix_seconds_round_trip() {
        let text = "2026-03-01T07:15:00.250Z";
        let t = unix_s(text).unwrap();
        assert_eq!(from_unix_s(t).as_deref(), Some(text));
        assert_eq!(from_unix_s(f64::NAN), None);
        assert_eq!(from_unix_s(1e300), None);
    }
}
