//! Sending an e-mail through the service's SMTP server (`lettre`).

use std::time::Duration;

use lettre::{
    AsyncSmtpTransport, AsyncTransport as _, Message, Tokio1Executor, message::header::ContentType,
    transport::smtp::authentication::Credentials,
};

/// The SMTP server (`--smtp-host`, `--smtp-port`, `--smtp-user`, `PUMPWATCH_SMTP_PASSWORD`,
/// `--smtp-from`). Plain SMTP: a relay on the plant's network or this machine.
#[derive(Debug, Clone)]
pub struct SmtpSettings {
    pub host: String,
    pub port: u16,
    pub username: Option<String>,
    pub password: Option<String>,
    /// The sender, `PumpWatch <pumpwatch@plant.example>`.
    pub from: String,
}

/// How one attempt went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The server took it (its reply code, 250).
    Delivered { code: u16 },
    /// A transient failure (4xx reply, no connection): retried.
    Retry { code: Option<u16>, error: String },
    /// Refused for good (5xx reply, a bad address).
    Refused { code: Option<u16>, error: String },
}

/// Send `subject` and `text` to `to`, with the idempotency key as its Message-ID (a mail
/// client shows a retried copy once).
pub async fn send(
    smtp: &SmtpSettings,
    to: &str,
    key: &str,
    subject: &str,
    text: String,
    timeout: Duration,
) -> Outcome {
    let refused = |error: String| Outcome::Refused { code: None, error };
    let from = match smtp.from.parse() {
        Ok(a) => a,
        Err(e) => return refused(format!("the sender {:?}: {e}", smtp.from)),
    };
    let to_address = match to.parse() {
        Ok(a) => a,
        Err(e) => return refused(format!("the address {to:?}: {e}")),
    };
    let message = Message::builder()
        .from(from)
        .to(to_address)
        .subject(subject)
        .message_id(Some(format!("<{key}@pumpwatch>")))
        .header(ContentType::TEXT_PLAIN)
        .body(text);
    let message = match message {
        Ok(m) => m,
        Err(e) => return refused(format!("building the message: {e}")),
    };
    let mut transport = AsyncSmtpTransport::<Tokio1Executor>::builder_dangerous(&smtp.host)
        .port(smtp.port)
        .timeout(Some(timeout));
    if let (Some(user), Some(password)) = (&smtp.username, &smtp.password) {
        transport = transport.credentials(Credentials::new(user.clone(), password.clone()));
    }
    match transport.build().send(message).await {
        Ok(response) => Outcome::Delivered {
            code: code(&response.code().to_string()).unwrap_or(250),
        },
        Err(e) => {
            let reply = e.status().and_then(|c| code(&c.to_string()));
            let error = format!("SMTP {}:{}: {e}", smtp.host, smtp.port);
            if e.is_permanent() {
                Outcome::Refused { code: reply, error }
            } else {
                Outcome::Retry { code: reply, error }
            }
        }
    }
}

fn code(text: &str) -> Option<u16> {
    text.get(..3)?.parse().ok()
}
