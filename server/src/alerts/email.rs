//! Sending an e-mail through the service's SMTP server (`lettre`).

use std::time::Duration;

use lettre::{
    AsyncSmtpTransport, AsyncTransport as _, Message, Tokio1Executor,
    message::header::ContentType,
    transport::smtp::{
        authentication::Credentials,
        client::{Certificate, CertificateStore, Tls, TlsParameters},
    },
};

/// The SMTP server (`--smtp-host`, `--smtp-port`, `--smtp-tls`, `--smtp-user`,
/// `PUMPWATCH_SMTP_PASSWORD`, `--smtp-from`).
#[derive(Debug, Clone)]
pub struct SmtpSettings {
    pub host: String,
    pub port: u16,
    /// How the connection is secured.
    pub tls: SmtpTls,
    pub username: Option<String>,
    pub password: Option<String>,
    /// The sender, `PumpWatch <pumpwatch@plant.example>`.
    pub from: String,
}

/// How the SMTP connection is secured (`--smtp-tls`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SmtpTls {
    /// Plain SMTP, nothing encrypted: a relay on this machine or a trusted network only.
    None,
    /// Plain at first, then `STARTTLS` before anything is sent; a server that does not offer
    /// it is an error, never a fall-back to plain text (port 587, or 25).
    #[default]
    Starttls,
    /// TLS from the first byte ("implicit TLS", SMTPS, port 465).
    Tls,
}

impl SmtpTls {
    /// The port a mode is usually served on.
    pub fn default_port(self) -> u16 {
        match self {
            Self::None => 25,
            Self::Starttls => 587,
            Self::Tls => 465,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Starttls => "starttls",
            Self::Tls => "tls",
        }
    }
}

/// lettre's TLS for `smtp`: rustls (on ring, lettre's `ring` feature) with Mozilla's roots and
/// the extra ones, the certificate checked against the host name.
fn tls_of(
    smtp: &SmtpSettings,
    extra: &super::tls::ExtraRoots,
) -> Result<Tls, lettre::transport::smtp::Error> {
    if smtp.tls == SmtpTls::None {
        return Ok(Tls::None);
    }
    let mut parameters =
        TlsParameters::builder(smtp.host.clone()).certificate_store(CertificateStore::WebpkiRoots);
    for der in extra.certs.iter() {
        parameters = parameters.add_root_certificate(Certificate::from_der(der.to_vec())?);
    }
    let parameters = parameters.build_rustls()?;
    Ok(match smtp.tls {
        SmtpTls::Tls => Tls::Wrapper(parameters),
        _ => Tls::Required(parameters),
    })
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
    extra_roots: &super::tls::ExtraRoots,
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
    let tls = match tls_of(smtp, extra_roots) {
        Ok(t) => t,
        Err(e) => return refused(format!("the TLS settings for {}: {e}", smtp.host)),
    };
    let mut transport = AsyncSmtpTransport::<Tokio1Executor>::builder_dangerous(&smtp.host)
        .port(smtp.port)
        .tls(tls)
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
            let error = format!(
                "SMTP {}:{} ({}): {}",
                smtp.host,
                smtp.port,
                smtp.tls.as_str(),
                describe(&e)
            );
            if e.is_permanent() {
                Outcome::Refused { code: reply, error }
            } else {
                Outcome::Retry { code: reply, error }
            }
        }
    }
}

/// An error with its causes (a TLS failure says why: "invalid peer certificate: UnknownIssuer").
fn describe(e: &lettre::transport::smtp::Error) -> String {
    let mut text = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        let more = s.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        source = s.source();
    }
    text
}

fn code(text: &str) -> Option<u16> {
    text.get(..3)?.parse().ok()
}
