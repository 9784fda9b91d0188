//! TLS for the alert clients — webhooks over HTTPS and SMTP with STARTTLS or implicit TLS: rustls
//! on the `ring` crypto provider (reqwest's and lettre's defaults would bring aws-lc-rs, which
//! needs cmake to build), trusting Mozilla's roots (`webpki-roots`) and the certificates of the
//! service's `--tls-ca-file` (a plant's own CA, or a test's).

use std::{path::Path, sync::Arc};

use rustls::{
    ClientConfig, RootCertStore,
    crypto::CryptoProvider,
    pki_types::{CertificateDer, pem::PemObject as _},
};

/// The certificates trusted besides the public roots (`--tls-ca-file`), DER.
#[derive(Debug, Clone, Default)]
pub struct ExtraRoots {
    /// Where they were read from (for messages), if from a file.
    pub source: Option<String>,
    pub certs: Arc<Vec<CertificateDer<'static>>>,
}

impl ExtraRoots {
    pub fn new(certs: Vec<CertificateDer<'static>>) -> Self {
        Self {
            source: None,
            certs: Arc::new(certs),
        }
    }

    /// The certificates of a PEM file (one or more `BEGIN CERTIFICATE` blocks); an error names
    /// the file and says what is wrong with it.
    pub fn from_pem_file(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path)
            .map_err(|e| format!("reading the CA file {}: {e}", path.display()))?;
        let certs = CertificateDer::pem_slice_iter(&bytes)
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("the CA file {}: not PEM certificates: {e}", path.display()))?;
        if certs.is_empty() {
            return Err(format!(
                "the CA file {} holds no PEM certificate (`-----BEGIN CERTIFICATE-----`)",
                path.display()
            ));
        }
        // Each must be a certificate rustls can use as a trust anchor.
        let mut store = RootCertStore::empty();
        for (i, cert) in certs.iter().enumerate() {
            store.add(cert.clone()).map_err(|e| {
                format!(
                    "the CA file {}: certificate {} cannot be trusted: {e}",
                    path.display(),
                    i + 1
                )
            })?;
        }
        Ok(Self {
            source: Some(path.display().to_string()),
            certs: Arc::new(certs),
        })
    }
}

/// The `ring` provider, as every alert client's TLS uses. rustls 0.23.48 deprecated it for its
/// lack of post-quantum key exchange (aws-lc-rs has it); ring is the provider this build can
/// compile without cmake, and classical ECDHE is what SMTP relays and webhook receivers speak.
#[allow(deprecated)]
pub fn provider() -> Arc<CryptoProvider> {
    Arc::new(rustls::crypto::ring::default_provider())
}

/// Make `ring` the process's default rustls provider, if no other is (reqwest, built without a
/// provider of its own, needs one for any client not given a configuration): idempotent.
pub fn install_default_provider() {
    if CryptoProvider::get_default().is_none() {
        // Another thread may have installed one meanwhile: either is ring, or the caller's.
        let _ = CryptoProvider::install_default(Arc::unwrap_or_clone(provider()));
    }
}

/// Mozilla's roots and `extra`.
pub fn roots(extra: &ExtraRoots) -> RootCertStore {
    let mut store = RootCertStore {
        roots: webpki_roots::TLS_SERVER_ROOTS.to_vec(),
    };
    // Checked when read (`from_pem_file`); a test's own list may hold one that is not usable,
    // which then is simply not trusted.
    let (_added, _ignored) = store.add_parsable_certificates(extra.certs.iter().cloned());
    store
}

/// The webhook client's TLS: TLS 1.2 and 1.3 on ring, the roots above, no client certificate.
pub fn client_config(extra: &ExtraRoots) -> ClientConfig {
    ClientConfig::builder_with_provider(provider())
        .with_safe_default_protocol_versions()
        .expect("ring supports the default TLS versions")
        .with_root_certificates(roots(extra))
        .with_no_client_auth()
}
