//! Settings for `pumpwatch serve` and `pumpwatch worker`: each flag also from a `PUMPWATCH_…`
//! environment variable.

use std::{net::SocketAddr, path::PathBuf};

/// Options of `pumpwatch serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on (port 0 picks a free port).
    #[arg(long, env = "PUMPWATCH_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,

    /// The store: `sqlite:FILE` (the file and its folder are created) or
    /// `postgres://USER@HOST/DB` (several processes may share it); migrated at start.
    #[arg(
        long,
        env = "PUMPWATCH_DATABASE",
        default_value = "sqlite:pumpwatch.db"
    )]
    pub database: String,

    /// Folder served at `/`: `index.html`, `style.css` and the frontend bundle in `pkg/`.
    #[arg(long, env = "PUMPWATCH_STATIC_DIR", default_value = "static")]
    pub static_dir: PathBuf,

    /// Largest request body, bytes (an uploaded log and its form): larger ones get 413.
    #[arg(long, env = "PUMPWATCH_MAX_UPLOAD_BYTES", value_name = "BYTES", default_value_t = 64 << 20)]
    pub max_upload_bytes: usize,

    /// Job workers in this process (0: none, the queue waits for another process). Each runs
    /// one job at a time; model runs never outnumber the cores whatever this is.
    #[arg(long, env = "PUMPWATCH_WORKERS", value_name = "N", default_value_t = 2)]
    pub workers: usize,

    /// Longest a request may take, seconds, before it is answered 503 (SSE streams excepted).
    #[arg(
        long = "request-timeout",
        env = "PUMPWATCH_REQUEST_TIMEOUT",
        value_name = "SECONDS",
        default_value_t = 60
    )]
    pub request_timeout_s: u64,

    /// Most unfinished (queued or running) jobs one user may have: more get 429.
    #[arg(
        long,
        env = "PUMPWATCH_MAX_JOBS_PER_USER",
        value_name = "N",
        default_value_t = 200
    )]
    pub max_jobs_per_user: i64,

    /// How long a job's lease lasts without a heartbeat, seconds: a job whose process died is
    /// taken up again this long after its last heartbeat.
    #[arg(
        long = "job-lease",
        env = "PUMPWATCH_JOB_LEASE",
        value_name = "SECONDS",
        default_value_t = 30
    )]
    pub job_lease_s: u64,

    /// Lifetime of a browser session, hours.
    #[arg(
        long,
        env = "PUMPWATCH_SESSION_HOURS",
        value_name = "HOURS",
        default_value_t = 12
    )]
    pub session_hours: u64,

    /// Name of the admin account made on first start (an empty database).
    #[arg(
        long,
        env = "PUMPWATCH_ADMIN_USER",
        value_name = "NAME",
        default_value = "admin"
    )]
    pub admin_user: String,

    /// Password of that account (from the environment: flags show in `ps`). Without it a
    /// password is generated and printed once to the log.
    #[arg(
        long,
        env = "PUMPWATCH_ADMIN_PASSWORD",
        value_name = "PASSWORD",
        hide_env_values = true
    )]
    pub admin_password: Option<String>,

    /// Proxies in front of this server, by address or network (`10.0.0.0/8,192.0.2.7`): only
    /// when the peer is one of them is the client's address read from `X-Forwarded-For` (else
    /// `Forwarded`), as the rightmost hop that is not a trusted proxy. From anyone else those
    /// headers are ignored. The sign-in throttle counts by that address.
    #[arg(
        long = "trusted-proxy",
        env = "PUMPWATCH_TRUSTED_PROXIES",
        value_name = "CIDR",
        value_delimiter = ',',
        num_args = 1..,
        value_parser = crate::auth::client_addr::parse_net
    )]
    pub trusted_proxies: Vec<ipnet::IpNet>,

    /// On an empty database, seed a demo fleet (pump type, a dozen pumps at three sites with
    /// 6–18 months of rig tests, a trained and calibrated estimator, one account per role, their
    /// passwords printed at start) through the job queue.
    #[arg(long, env = "PUMPWATCH_DEMO")]
    pub demo: bool,

    #[command(flatten)]
    pub alerts: AlertArgs,
}

/// Options of `pumpwatch worker`: a process that runs jobs from the store's queue and serves no
/// HTTP (next to `serve --workers 0` processes on the same PostgreSQL database).
#[derive(Debug, Clone, clap::Args)]
pub struct WorkerArgs {
    /// The store: `postgres://USER@HOST/DB`, or `sqlite:FILE` beside a server on this machine.
    #[arg(
        long,
        env = "PUMPWATCH_DATABASE",
        default_value = "sqlite:pumpwatch.db"
    )]
    pub database: String,

    /// Job workers in this process, each running one job at a time (model runs never
    /// outnumber the cores whatever this is).
    #[arg(long, env = "PUMPWATCH_WORKERS", value_name = "N", default_value_t = 2)]
    pub workers: usize,

    /// How long a job's lease lasts without a heartbeat, seconds (as for `serve`).
    #[arg(
        long = "job-lease",
        env = "PUMPWATCH_JOB_LEASE",
        value_name = "SECONDS",
        default_value_t = 30
    )]
    pub job_lease_s: u64,

    #[command(flatten)]
    pub alerts: AlertArgs,
}

/// How alerts are found and delivered (`serve` and `worker`: any worker may send them).
#[derive(Debug, Clone, clap::Args)]
pub struct AlertArgs {
    /// A pump whose projected limit date comes this close (or is past) gets an event, days.
    #[arg(
        long = "alert-horizon-days",
        env = "PUMPWATCH_ALERT_HORIZON_DAYS",
        value_name = "DAYS",
        default_value_t = 90
    )]
    pub horizon_days: u64,

    /// The dashboard's address as its users reach it (`https://pumpwatch.plant.example`), for
    /// the links in alerts; default: the address `serve` listens on.
    #[arg(long, env = "PUMPWATCH_PUBLIC_URL", value_name = "URL")]
    pub public_url: Option<String>,

    /// Wait after a delivery's first failed attempt, ms; it doubles with each further one up to
    /// `--delivery-retry-max-ms`.
    #[arg(
        long,
        env = "PUMPWATCH_DELIVERY_RETRY_BASE_MS",
        value_name = "MS",
        default_value_t = 30_000
    )]
    pub delivery_retry_base_ms: u64,

    /// Longest wait between two attempts of a delivery, ms.
    #[arg(
        long,
        env = "PUMPWATCH_DELIVERY_RETRY_MAX_MS",
        value_name = "MS",
        default_value_t = 3_600_000
    )]
    pub delivery_retry_max_ms: u64,

    /// A delivery still failing this long after it was queued is marked failed, seconds.
    #[arg(
        long = "delivery-give-up",
        env = "PUMPWATCH_DELIVERY_GIVE_UP",
        value_name = "SECONDS",
        default_value_t = 86_400
    )]
    pub delivery_give_up_s: u64,

    /// Longest wait for a webhook's answer or an SMTP exchange, seconds.
    #[arg(
        long = "delivery-timeout",
        env = "PUMPWATCH_DELIVERY_TIMEOUT",
        value_name = "SECONDS",
        default_value_t = 10
    )]
    pub delivery_timeout_s: u64,

    /// The hour (UTC, 0–23) at which daily digests go out.
    #[arg(
        long,
        env = "PUMPWATCH_DIGEST_HOUR",
        value_name = "HOUR",
        default_value_t = 6,
        value_parser = clap::value_parser!(u32).range(0..24)
    )]
    pub digest_hour: u32,

    /// How often digests go out, hours, from `--digest-hour` on: 24 (daily), or a shift's length
    /// (8: at that hour and 8 and 16 hours later). Each holds the events of the period before it.
    #[arg(
        long = "digest-every-hours",
        env = "PUMPWATCH_DIGEST_EVERY_HOURS",
        value_name = "HOURS",
        default_value_t = 24,
        value_parser = parse_digest_every
    )]
    pub digest_every_hours: u64,

    /// The SMTP server for e-mail alerts; without it e-mail deliveries fail, saying so.
    #[arg(long, env = "PUMPWATCH_SMTP_HOST", value_name = "HOST")]
    pub smtp_host: Option<String>,

    /// How the SMTP connection is secured: `starttls` (plain, then STARTTLS before anything is
    /// sent; refused if the server does not offer it), `tls` (implicit TLS, SMTPS) or `none`
    /// (plain SMTP: only to a relay on this machine or a trusted network).
    #[arg(
        long,
        env = "PUMPWATCH_SMTP_TLS",
        value_name = "MODE",
        value_enum,
        default_value_t = crate::alerts::email::SmtpTls::Starttls
    )]
    pub smtp_tls: crate::alerts::email::SmtpTls,

    /// The SMTP server's port; default 587 with `starttls`, 465 with `tls`, 25 with `none`.
    #[arg(long, env = "PUMPWATCH_SMTP_PORT", value_name = "PORT")]
    pub smtp_port: Option<u16>,

    /// The SMTP account, if the server wants one (its password in `PUMPWATCH_SMTP_PASSWORD`).
    #[arg(long, env = "PUMPWATCH_SMTP_USER", value_name = "NAME")]
    pub smtp_user: Option<String>,

    #[arg(
        long,
        env = "PUMPWATCH_SMTP_PASSWORD",
        value_name = "PASSWORD",
        hide_env_values = true
    )]
    pub smtp_password: Option<String>,

    /// A PEM file of CA certificates to trust besides the public (Mozilla) roots, for HTTPS
    /// webhooks and SMTP over TLS: a plant's own CA (or the system's store,
    /// `/etc/ssl/certs/ca-certificates.crt`). Read at start: a bad file stops the service.
    #[arg(
        long,
        env = "PUMPWATCH_TLS_CA_FILE",
        value_name = "FILE",
        value_parser = parse_ca_file
    )]
    pub tls_ca_file: Option<crate::alerts::tls::ExtraRoots>,

    /// The sender of alert e-mails.
    #[arg(
        long,
        env = "PUMPWATCH_SMTP_FROM",
        value_name = "ADDRESS",
        default_value = "PumpWatch <pumpwatch@localhost>"
    )]
    pub smtp_from: String,
}

impl AlertArgs {
    /// The settings, with `listening` as the public URL unless one was given.
    pub fn settings(&self, listening: Option<SocketAddr>) -> crate::alerts::AlertSettings {
        use std::time::Duration;
        let defaults = crate::alerts::AlertSettings::default();
        crate::alerts::AlertSettings {
            horizon: Duration::from_secs(self.horizon_days.saturating_mul(86_400)),
            public_url: self
                .public_url
                .clone()
                .or_else(|| listening.map(|a| format!("http://{a}")))
                .unwrap_or(defaults.public_url),
            retry_base: Duration::from_millis(self.delivery_retry_base_ms.max(1)),
            retry_max: Duration::from_millis(self.delivery_retry_max_ms.max(1)),
            give_up_after: Duration::from_secs(self.delivery_give_up_s),
            send_timeout: Duration::from_secs(self.delivery_timeout_s.max(1)),
            digest_hour_utc: self.digest_hour,
            digest_period: Duration::from_secs(self.digest_every_hours * 3600),
            smtp: self
                .smtp_host
                .clone()
                .map(|host| crate::alerts::email::SmtpSettings {
                    host,
                    port: self
                        .smtp_port
                        .unwrap_or_else(|| self.smtp_tls.default_port()),
                    tls: self.smtp_tls,
                    username: self.smtp_user.clone(),
                    password: self.smtp_password.clone(),
                    from: self.smtp_from.clone(),
                }),
            extra_roots: self.tls_ca_file.clone().unwrap_or_default(),
        }
    }
}

/// `--digest-every-hours`: a divisor of 24, so that digests fall at the same hours every day.
fn parse_digest_every(raw: &str) -> Result<u64, String> {
    match raw.trim().parse::<u64>() {
        Ok(h) if h > 0 && 24 % h == 0 => Ok(h),
        _ => Err(format!(
            "{raw:?}: give hours that divide a day: 1, 2, 3, 4, 6, 8, 12 or 24"
        )),
    }
}

/// `--tls-ca-file`: read and checked when the flags are, so that a bad file is said at start.
fn parse_ca_file(raw: &str) -> Result<crate::alerts::tls::ExtraRoots, String> {
    crate::alerts::tls::ExtraRoots::from_pem_file(std::path::Path::new(raw))
}

/// Options of `pumpwatch migrate-store`.
#[derive(Debug, Clone, clap::Args)]
pub struct MigrateStoreArgs {
    /// The store to copy: `sqlite:FILE` or `postgres://USER@HOST/DB` (read only).
    #[arg(long, value_name = "URL")]
    pub from: String,

    /// The new store: created and migrated if need be, and holding no rows yet.
    #[arg(long, value_name = "URL")]
    pub to: String,
}
