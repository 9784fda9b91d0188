//! Receivers the alert tests run on random ports: a webhook receiver (HTTP or HTTPS) that
//! verifies each request's HMAC-SHA256 itself (with the `hmac` crate, not the server's code) and
//! answers as scripted, and a minimal SMTP server (plain, STARTTLS or implicit TLS) that keeps
//! the messages it is given. TLS with a CA made for the test run ([`TestCa`]).

use std::{
    collections::VecDeque,
    sync::{
        Arc, Mutex,
        atomic::{AtomicUsize, Ordering},
    },
    time::Duration,
};

use axum::{
    Router,
    body::Bytes,
    extract::State,
    http::{HeaderMap, StatusCode},
    routing::post,
};
use hmac::{KeyInit as _, Mac as _};
use rustls::pki_types::{CertificateDer, PrivateKeyDer, PrivatePkcs8KeyDer};
use tokio::{
    io::{AsyncBufReadExt as _, AsyncRead, AsyncWrite, AsyncWriteExt as _, BufReader},
    net::{TcpListener, TcpStream},
};
use tokio_rustls::TlsAcceptor;

/// A certificate authority made for one test, and a server certificate it signed for
/// `127.0.0.1` and `localhost` (rcgen, on ring).
#[derive(Debug, Clone)]
pub struct TestCa {
    pub cert: CertificateDer<'static>,
    pub pem: String,
    pub server: Arc<rustls::ServerConfig>,
}

impl TestCa {
    pub fn new(name: &str) -> Self {
        use rcgen::{
            BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer,
            KeyPair, KeyUsagePurpose,
        };
        let ca_key = KeyPair::generate().unwrap();
        let mut params = CertificateParams::new(Vec::<String>::new()).unwrap();
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        params.distinguished_name.push(DnType::CommonName, name);
        params.key_usages = vec![
            KeyUsagePurpose::KeyCertSign,
            KeyUsagePurpose::CrlSign,
            KeyUsagePurpose::DigitalSignature,
        ];
        let ca = params.self_signed(&ca_key).unwrap();
        let issuer = Issuer::new(params, ca_key);
        let key = KeyPair::generate().unwrap();
        let mut leaf =
            CertificateParams::new(vec!["127.0.0.1".to_owned(), "localhost".to_owned()]).unwrap();
        leaf.distinguished_name
            .push(DnType::CommonName, "localhost");
        leaf.extended_key_usages
            .push(ExtendedKeyUsagePurpose::ServerAuth);
        leaf.use_authority_key_identifier_extension = true;
        let leaf = leaf.signed_by(&key, &issuer).unwrap();
        let server =
            rustls::ServerConfig::builder_with_provider(pumpwatch_server::alerts::tls::provider())
                .with_safe_default_protocol_versions()
                .unwrap()
                .with_no_client_auth()
                .with_single_cert(
                    vec![leaf.der().clone(), ca.der().clone()],
                    PrivateKeyDer::Pkcs8(PrivatePkcs8KeyDer::from(key.serialize_der())),
                )
                .unwrap();
        Self {
            cert: ca.der().clone(),
            pem: ca.pem(),
            server: Arc::new(server),
        }
    }

    pub fn acceptor(&self) -> TlsAcceptor {
        TlsAcceptor::from(self.server.clone())
    }
}

/// A TCP listener whose connections are TLS (for `axum::serve`): a failed handshake is counted
/// and the next connection taken.
struct TlsListener {
    tcp: TcpListener,
    acceptor: TlsAcceptor,
    failed_handshakes: Arc<AtomicUsize>,
}

impl axum::serve::Listener for TlsListener {
    type Io = tokio_rustls::server::TlsStream<TcpStream>;
    type Addr = std::net::SocketAddr;

    async fn accept(&mut self) -> (Self::Io, Self::Addr) {
        loop {
            let Ok((tcp, addr)) = self.tcp.accept().await else {
                tokio::time::sleep(Duration::from_millis(10)).await;
                continue;
            };
            match self.acceptor.accept(tcp).await {
                Ok(tls) => return (tls, addr),
                Err(_) => {
                    self.failed_handshakes.fetch_add(1, Ordering::SeqCst);
                }
            }
        }
    }

    fn local_addr(&self) -> std::io::Result<Self::Addr> {
        self.tcp.local_addr()
    }
}

/// How the receiver answers one request.
#[derive(Debug, Clone, Copy)]
pub enum Answer {
    Status(u16),
    /// Never answer (the sender is killed meanwhile).
    Hold,
}

/// One request as received.
#[derive(Debug, Clone)]
pub struct Received {
    pub key: String,
    pub timestamp: i64,
    pub signature: String,
    pub body: Vec<u8>,
    /// Whether the signature is the secret's HMAC of `timestamp.body`.
    pub verified: bool,
}

impl Received {
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).expect("a JSON body")
    }
}

#[derive(Debug, Clone)]
struct Shared {
    secret: String,
    script: Arc<Mutex<VecDeque<Answer>>>,
    got: Arc<Mutex<Vec<Received>>>,
}

/// A webhook receiver at `url`: answers the scripted answers in turn, then 200.
#[derive(Debug, Clone)]
pub struct Receiver {
    pub url: String,
    got: Arc<Mutex<Vec<Received>>>,
    failed_handshakes: Arc<AtomicUsize>,
}

impl Receiver {
    pub async fn start(secret: &str, script: Vec<Answer>) -> Self {
        Self::start_with(secret, script, None).await
    }

    /// The same over HTTPS, with `ca`'s server certificate (`https://127.0.0.1:…/hook`).
    pub async fn start_tls(secret: &str, script: Vec<Answer>, ca: &TestCa) -> Self {
        Self::start_with(secret, script, Some(ca)).await
    }

    async fn start_with(secret: &str, script: Vec<Answer>, tls: Option<&TestCa>) -> Self {
        let shared = Shared {
            secret: secret.to_owned(),
            script: Arc::new(Mutex::new(script.into())),
            got: Arc::default(),
        };
        let got = shared.got.clone();
        let router = Router::new()
            .route("/hook", post(receive))
            .with_state(shared);
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let failed_handshakes = Arc::new(AtomicUsize::new(0));
        let url = match tls {
            None => {
                tokio::spawn(async move { axum::serve(listener, router).await });
                format!("http://{addr}/hook")
            }
            Some(ca) => {
                let listener = TlsListener {
                    tcp: listener,
                    acceptor: ca.acceptor(),
                    failed_handshakes: failed_handshakes.clone(),
                };
                tokio::spawn(async move { axum::serve(listener, router).await });
                format!("https://{addr}/hook")
            }
        };
        Self {
            url,
            got,
            failed_handshakes,
        }
    }

    /// TLS handshakes that failed (the client did not trust the certificate).
    pub fn failed_handshakes(&self) -> usize {
        self.failed_handshakes.load(Ordering::SeqCst)
    }

    pub fn received(&self) -> Vec<Received> {
        self.got.lock().unwrap().clone()
    }

    /// Wait until `n` requests have come (at most `timeout`).
    pub async fn wait_for(&self, n: usize, timeout: Duration) -> Vec<Received> {
        let start = std::time::Instant::now();
        loop {
            let got = self.received();
            if got.len() >= n {
                return got;
            }
            assert!(
                start.elapsed() < timeout,
                "{} of {n} requests at {} after {timeout:?}",
                got.len(),
                self.url
            );
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
    }
}

/// The receiver's check, as a subscriber would write it: HMAC-SHA256 keyed by the secret over
/// `timestamp.body`, compared in constant time with the hex after `sha256=`.
pub fn verify(secret: &str, timestamp: &str, body: &[u8], signature: &str) -> bool {
    let Some(hex) = signature.strip_prefix("sha256=") else {
        return false;
    };
    let Ok(tag) = (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(hex.get(i..i + 2).unwrap_or("zz"), 16))
        .collect::<Result<Vec<u8>, _>>()
    else {
        return false;
    };
    let mut mac = hmac::Hmac::<sha2_hmac::Sha256>::new_from_slice(secret.as_bytes()).unwrap();
    mac.update(timestamp.as_bytes());
    mac.update(b".");
    mac.update(body);
    mac.verify_slice(&tag).is_ok()
}

async fn receive(State(s): State<Shared>, headers: HeaderMap, body: Bytes) -> StatusCode {
    let header = |name: &str| {
        headers
            .get(name)
            .and_then(|v| v.to_str().ok())
            .unwrap_or_default()
            .to_owned()
    };
    let timestamp = header("x-pumpwatch-timestamp");
    let signature = header("x-pumpwatch-signature");
    let received = Received {
        key: header("x-pumpwatch-delivery"),
        timestamp: timestamp.parse().unwrap_or(0),
        verified: verify(&s.secret, &timestamp, &body, &signature),
        signature,
        body: body.to_vec(),
    };
    s.got.lock().unwrap().push(received);
    let answer = s
        .script
        .lock()
        .unwrap()
        .pop_front()
        .unwrap_or(Answer::Status(200));
    match answer {
        Answer::Status(code) => StatusCode::from_u16(code).unwrap(),
        Answer::Hold => {
            tokio::time::sleep(Duration::from_secs(600)).await;
            StatusCode::OK
        }
    }
}

/// Each message: its envelope recipients and its text.
type Mailbox = Arc<Mutex<Vec<(Vec<String>, String)>>>;

/// How the SMTP sink's connections are secured.
#[derive(Clone)]
pub enum SinkTls {
    /// Plain SMTP; no STARTTLS offered.
    None,
    /// STARTTLS offered, and required before `MAIL FROM` (530 until then).
    StartTls(TlsAcceptor),
    /// TLS from the first byte (SMTPS).
    Implicit(TlsAcceptor),
}

impl std::fmt::Debug for SinkTls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::None => "None",
            Self::StartTls(_) => "StartTls",
            Self::Implicit(_) => "Implicit",
        })
    }
}

/// A minimal SMTP server (RFC 5321's commands lettre sends, and STARTTLS, RFC 3207): each
/// message's envelope recipients and its text.
#[derive(Debug, Clone)]
pub struct SmtpSink {
    pub port: u16,
    got: Mailbox,
    failed_handshakes: Arc<AtomicUsize>,
}

impl SmtpSink {
    pub async fn start() -> Self {
        Self::start_with(SinkTls::None).await
    }

    pub async fn start_with(tls: SinkTls) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let port = listener.local_addr().unwrap().port();
        let got: Mailbox = Arc::default();
        let failed_handshakes = Arc::new(AtomicUsize::new(0));
        let store = got.clone();
        let failed = failed_handshakes.clone();
        tokio::spawn(async move {
            loop {
                let Ok((socket, _)) = listener.accept().await else {
                    return;
                };
                let (store, tls, failed) = (store.clone(), tls.clone(), failed.clone());
                tokio::spawn(async move {
                    let _ = connection(socket, store, tls, failed).await;
                });
            }
        });
        Self {
            port,
            got,
            failed_handshakes,
        }
    }

    pub fn messages(&self) -> Vec<(Vec<String>, String)> {
        self.got.lock().unwrap().clone()
    }

    pub fn failed_handshakes(&self) -> usize {
        self.failed_handshakes.load(Ordering::SeqCst)
    }

    pub async fn wait_for(&self, n: usize, timeout: Duration) -> Vec<(Vec<String>, String)> {
        let start = std::time::Instant::now();
        loop {
            let got = self.messages();
            if got.len() >= n {
                return got;
            }
            assert!(
                start.elapsed() < timeout,
                "{} of {n} e-mails after {timeout:?}",
                got.len()
            );
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
    }
}

async fn connection(
    socket: TcpStream,
    store: Mailbox,
    tls: SinkTls,
    failed: Arc<AtomicUsize>,
) -> std::io::Result<()> {
    let secured = |acceptor: TlsAcceptor, socket: TcpStream| async move {
        acceptor.accept(socket).await.inspect_err(|_| {
            failed.fetch_add(1, Ordering::SeqCst);
        })
    };
    match tls {
        SinkTls::None => session(BufReader::new(socket), store, false, true)
            .await
            .map(drop),
        SinkTls::Implicit(acceptor) => {
            let socket = secured(acceptor, socket).await?;
            session(BufReader::new(socket), store, false, true)
                .await
                .map(drop)
        }
        SinkTls::StartTls(acceptor) => {
            let plain = session(BufReader::new(socket), store.clone(), true, true).await?;
            if let Some(socket) = plain {
                let socket = secured(acceptor, socket).await?;
                session(BufReader::new(socket), store, false, false).await?;
            }
            Ok(())
        }
    }
}

/// One SMTP session on `io`. With `offer_starttls`, EHLO offers STARTTLS, mail is refused until
/// it is used, and on STARTTLS the plain stream is handed back to be secured; `greet`: a new
/// connection, not one just secured by STARTTLS.
async fn session<S: AsyncRead + AsyncWrite + Unpin>(
    mut io: BufReader<S>,
    store: Mailbox,
    offer_starttls: bool,
    greet: bool,
) -> std::io::Result<Option<S>> {
    // A fresh connection (plain, or implicit TLS) is greeted; after STARTTLS the client speaks
    // first (EHLO again).
    if greet {
        io.write_all(b"220 sink ESMTP\r\n").await?;
    }
    let mut recipients = Vec::new();
    let mut line = String::new();
    loop {
        line.clear();
        if io.read_line(&mut line).await? == 0 {
            return Ok(None);
        }
        let command = line.trim_end().to_ascii_uppercase();
        if command.starts_with("EHLO") || command.starts_with("HELO") {
            if offer_starttls {
                io.write_all(b"250-sink\r\n250 STARTTLS\r\n").await?;
            } else {
                io.write_all(b"250 sink\r\n").await?;
            }
        } else if command == "STARTTLS" && offer_starttls {
            io.write_all(b"220 go ahead\r\n").await?;
            io.flush().await?;
            return Ok(Some(io.into_inner()));
        } else if command.starts_with("MAIL FROM") && offer_starttls {
            io.write_all(b"530 must issue a STARTTLS command first\r\n")
                .await?;
        } else if command.starts_with("MAIL FROM") {
            recipients.clear();
            io.write_all(b"250 OK\r\n").await?;
        } else if command.starts_with("RCPT TO") {
            recipients.push(line.trim_end()[8..].trim().to_owned());
            io.write_all(b"250 OK\r\n").await?;
        } else if command == "DATA" {
            io.write_all(b"354 go on\r\n").await?;
            let mut data = String::new();
            loop {
                line.clear();
                if io.read_line(&mut line).await? == 0 {
                    return Ok(None);
                }
                if line == ".\r\n" || line == ".\n" {
                    break;
                }
                data.push_str(&line);
            }
            store
                .lock()
                .unwrap()
                .push((std::mem::take(&mut recipients), data));
            io.write_all(b"250 queued\r\n").await?;
        } else if command == "QUIT" {
            io.write_all(b"221 bye\r\n").await?;
            return Ok(None);
        } else {
            io.write_all(b"250 OK\r\n").await?;
        }
    }
}
