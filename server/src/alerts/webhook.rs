//! Sending a webhook: one signed `POST`, and what its answer means for the delivery.

use std::time::Duration;

use super::signature::{DELIVERY_HEADER, SIGNATURE_HEADER, TIMESTAMP_HEADER, sign};

/// How one attempt went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// A 2xx: delivered.
    Delivered { status: u16 },
    /// It may pass later (5xx, 408, 425, 429, no connection, a timeout): retried with backoff.
    Retry { status: Option<u16>, error: String },
    /// The receiver refused this message (another 4xx, or a redirect, which a signed webhook
    /// does not follow): retrying the same body would get the same answer.
    Refused { status: u16, error: String },
}

/// The HTTP client deliveries share: HTTP, or HTTPS with rustls on ring trusting the public
/// roots and `extra` (`super::tls`); no redirects followed (the URL is the subscription's).
pub fn client(extra: &super::tls::ExtraRoots) -> reqwest::Client {
    // For any other reqwest client in this process (reqwest has no provider of its own here).
    super::tls::install_default_provider();
    reqwest::Client::builder()
        .tls_backend_preconfigured(super::tls::client_config(extra))
        .redirect(reqwest::redirect::Policy::none())
        .user_agent(concat!("PumpWatch/", env!("CARGO_PKG_VERSION")))
        .build()
        .expect("an HTTP client with a rustls configuration builds")
}

/// `POST` `body` to `url`, signed with `secret`, with idempotency key `key`.
pub async fn post(
    client: &reqwest::Client,
    url: &str,
    secret: &str,
    key: &str,
    body: &[u8],
    timeout: Duration,
) -> Outcome {
    let timestamp = chrono::Utc::now().timestamp();
    let request = client
        .post(url)
        .timeout(timeout)
        .header(reqwest::header::CONTENT_TYPE, "application/json")
        .header(DELIVERY_HEADER, key)
        .header(TIMESTAMP_HEADER, timestamp.to_string())
        .header(SIGNATURE_HEADER, sign(secret, timestamp, body))
        .body(body.to_vec());
    let response = match request.send().await {
        Ok(r) => r,
        Err(e) => {
            return Outcome::Retry {
                status: None,
                error: describe(&e),
            };
        }
    };
    let status = response.status().as_u16();
    if response.status().is_success() {
        return Outcome::Delivered { status };
    }
    // A little of what the receiver said, for the delivery log.
    let said: String = response
        .text()
        .await
        .unwrap_or_default()
        .chars()
        .take(200)
        .collect();
    let error = format!("the receiver answered {status}: {}", said.trim());
    match status {
        408 | 425 | 429 | 500..=599 => Outcome::Retry {
            status: Some(status),
            error,
        },
        _ => Outcome::Refused { status, error },
    }
}

/// A transport error with its causes ("error sending request: … connection refused").
fn describe(e: &reqwest::Error) -> String {
    let mut text = if e.is_timeout() {
        "no answer in time".to_owned()
    } else {
        e.to_string()
    };
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
