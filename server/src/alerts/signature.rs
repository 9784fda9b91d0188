//! The webhook signature: `X-PumpWatch-Signature: sha256=<hex>`, the HMAC-SHA256 keyed by the
//! subscription's secret of `<timestamp>.<body>`, with the attempt's Unix seconds in
//! `X-PumpWatch-Timestamp` — so a receiver checks that the body is ours and recent (a replayed
//! old request carries an old timestamp, which it cannot re-sign).

use hmac::{KeyInit as _, Mac as _};

// hmac 0.13 works on the `digest` 0.11 traits, which sha2 0.11 implements (the workspace's
// sha2 0.10 is on digest 0.10); both are already in the tree through sqlx's PostgreSQL driver.
type HmacSha256 = hmac::Hmac<sha2_hmac::Sha256>;

/// The header with the idempotency key.
pub const DELIVERY_HEADER: &str = "X-PumpWatch-Delivery";
/// The header with the attempt's Unix seconds.
pub const TIMESTAMP_HEADER: &str = "X-PumpWatch-Timestamp";
/// The header with the signature.
pub const SIGNATURE_HEADER: &str = "X-PumpWatch-Signature";

/// `sha256=` and the hex HMAC-SHA256 of `timestamp.body` keyed by `secret`.
pub fn sign(secret: &str, timestamp: i64, body: &[u8]) -> String {
    let mut mac = HmacSha256::new_from_slice(secret.as_bytes()).expect("HMAC takes any key");
    mac.update(timestamp.to_string().as_bytes());
    mac.update(b".");
    mac.update(body);
    let tag = mac.finalize().into_bytes();
    let mut out = String::with_capacity(7 + 64);
    out.push_str("sha256=");
    for b in tag.iter() {
        out.push_str(&format!("{b:02x}"));
    }
    out
}

/// Whether `signature` (the header's value) is `secret`'s for `timestamp` and `body`, compared
/// in constant time: what a receiver does (the API tests' receiver uses it).
pub fn verify(secret: &str, timestamp: i64, body: &[u8], signature: &str) -> bool {
    let Some(hex) = signature.strip_prefix("sha256=") else {
        return false;
    };
    let Some(tag) = decode_hex(hex) else {
        return false;
    };
    let mut mac = HmacSha256::new_from_slice(secret.as_bytes()).expect("HMAC takes any key");
    mac.update(timestamp.to_string().as_bytes());
    mac.update(b".");
    mac.update(body);
    mac.verify_slice(&tag).is_ok()
}

fn decode_hex(hex: &str) -> Option<Vec<u8>> {
    if !hex.len().is_multiple_of(2) {
        return None;
    }
    (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(hex.get(i..i + 2)?, 16).ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_rfc_4231_test_case_2() {
        // RFC 4231 §4.3: key "Jefe", data "what do ya want for nothing?". Our message is
        // `timestamp.body`, so split the data at its first '.'-free prefix: sign() of a body
        // with a timestamp cannot give the raw case, so check the MAC itself here.
        let mut mac = HmacSha256::new_from_slice(b"Jefe").unwrap();
        mac.update(b"what do ya want for nothing?");
        let tag: Vec<String> = mac
            .finalize()
            .into_bytes()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(
            tag.concat(),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }

    #[test]
    fn verifies_its_own_and_refuses_changes() {
        let body = br#"{"delivery":"event-1-subscription-2"}"#;
        let sig = sign("a secret of sixteen", 1_796_083_200, body);
        assert!(sig.starts_with("sha256=") && sig.len() == 7 + 64);
        assert!(verify("a secret of sixteen", 1_796_083_200, body, &sig));
        assert!(!verify("another secret....", 1_796_083_200, body, &sig));
        assert!(!verify("a secret of sixteen", 1_796_083_201, body, &sig));
        assert!(!verify("a secret of sixteen", 1_796_083_200, b"{}", &sig));
        assert!(!verify(
            "a secret of sixteen",
            1_796_083_200,
            body,
            &sig[7..]
        ));
        assert!(!verify(
            "a secret of sixteen",
            1_796_083_200,
            body,
            "sha256=zz"
        ));
    }
}
