//! Files sent as downloads: the `Content-Disposition` header of RFC 6266, whose file name may be
//! any text (a pump's serial such as `Ⱥ-7`, an uploaded log's own name): an ASCII `filename`
//! for old clients, and the exact name as `filename*=UTF-8''…` (RFC 8187, formerly 5987) for the
//! rest. Header values must be visible ASCII, so the raw name never goes into one.

use axum::{
    http::{HeaderValue, header},
    response::{IntoResponse, Response},
};
use percent_encoding::{AsciiSet, NON_ALPHANUMERIC, utf8_percent_encode};

/// What RFC 8187 `attr-char` leaves unencoded besides letters and digits.
const ATTR_CHAR: &AsciiSet = &NON_ALPHANUMERIC
    .remove(b'!')
    .remove(b'#')
    .remove(b'$')
    .remove(b'&')
    .remove(b'+')
    .remove(b'-')
    .remove(b'.')
    .remove(b'^')
    .remove(b'_')
    .remove(b'`')
    .remove(b'|')
    .remove(b'~');

/// `attachment; filename="…"` with the name in ASCII (any other character `_`), and
/// `; filename*=UTF-8''…` with the name itself when the ASCII one differs from it.
pub fn attachment(file_name: &str) -> HeaderValue {
    let ascii: String = file_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut value = format!("attachment; filename=\"{ascii}\"");
    if ascii != file_name {
        value.push_str("; filename*=UTF-8''");
        value.extend(utf8_percent_encode(file_name, ATTR_CHAR));
    }
    HeaderValue::from_str(&value).expect("only visible ASCII in the header value")
}

/// A CSV download.
pub fn csv_response(bytes: Vec<u8>, file_name: &str) -> Response {
    (
        [
            (
                header::CONTENT_TYPE,
                header::HeaderValue::from_static("text/csv; charset=utf-8"),
            ),
            (header::CONTENT_DISPOSITION, attachment(file_name)),
        ],
        bytes,
    )
        .into_response()
}

/// A stored file, byte for byte, as an attachment under its own name, its SHA-256 the ETag.
pub fn file_response(bytes: Vec<u8>, name: &str, sha: &str) -> Response {
    (
        [
            (
                header::CONTENT_TYPE,
                header::HeaderValue::from_static("application/octet-stream"),
            ),
            (header::CONTENT_DISPOSITION, attachment(name)),
            (
                header::ETAG,
                header::HeaderValue::from_str(&format!("\"{sha}\""))
                    .expect("a SHA-256 in hex is ASCII"),
            ),
        ],
        bytes,
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_names_are_sent_as_they_are() {
        assert_eq!(
            attachment("pumpwatch-fleet.csv"),
            "attachment; filename=\"pumpwatch-fleet.csv\""
        );
    }

    #[test]
    fn other_names_get_a_fallback_and_their_utf8_form() {
        assert_eq!(
            attachment("pumpwatch-Ⱥ 7\"x\\.csv"),
            "attachment; filename=\"pumpwatch-__7_x_.csv\"; \
             filename*=UTF-8''pumpwatch-%C8%BA%207%22x%5C.csv"
        );
        // Control characters and separators are encoded too: nothing can end the value early.
        assert_eq!(
            attachment("a;b\r\n=c"),
            "attachment; filename=\"a_b___c\"; filename*=UTF-8''a%3Bb%0D%0A%3Dc"
        );
    }
}
