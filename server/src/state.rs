//! The application state shared by every handler and job.

use std::{
    collections::HashMap,
    ops::Deref,
    path::PathBuf,
    sync::{Arc, Mutex, atomic::AtomicBool},
    thread,
    time::Duration,
};

use axum::extract::FromRef;
use tokio::sync::{Notify, Semaphore};

use crate::{
    alerts::AlertSettings,
    auth::rate_limit::{LoginThrottle, ThrottlePolicy},
    config::ServeArgs,
    db::Db,
};

/// Cheap to clone: one `Arc` around everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState(pub Arc<App>);

/// Limits and lifetimes, from [`ServeArgs`].
#[derive(Debug, Clone)]
pub struct Settings {
    pub max_upload_bytes: usize,
    pub request_timeout: Duration,
    pub max_jobs_per_user: i64,
    pub job_lease: Duration,
    pub session_lifetime: Duration,
    /// Peers whose forwarding headers name the client (`auth::client_addr`).
    pub trusted_proxies: Vec<ipnet::IpNet>,
    /// The sign-in throttle's thresholds.
    pub login_throttle: ThrottlePolicy,
    /// Events and their delivery.
    pub alerts: AlertSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_upload_bytes: 64 << 20,
            request_timeout: Duration::from_secs(60),
            max_jobs_per_user: 200,
            job_lease: Duration::from_secs(30),
            session_lifetime: Duration::from_secs(12 * 3600),
            trusted_proxies: Vec::new(),
            login_throttle: ThrottlePolicy::default(),
            alerts: AlertSettings::default(),
        }
    }
}

impl From<&ServeArgs> for Settings {
    fn from(args: &ServeArgs) -> Self {
        Self {
            max_upload_bytes: args.max_upload_bytes,
            request_timeout: Duration::from_secs(args.request_timeout_s.max(1)),
            max_jobs_per_user: args.max_jobs_per_user,
            job_lease: Duration::from_secs(args.job_lease_s.max(1)),
            session_lifetime: Duration::from_secs(args.session_hours.max(1) * 3600),
            trusted_proxies: args.trusted_proxies.clone(),
            login_throttle: ThrottlePolicy::default(),
            alerts: args.alerts.settings(Some(args.addr)),
        }
    }
}

/// What the service holds for its lifetime.
#[derive(Debug)]
pub struct App {
    /// The store's pool (migrated): SQLite or PostgreSQL.
    pub db: Db,
    /// The folder served at `/` (frontend bundle and assets).
    pub static_dir: PathBuf,
    /// One permit per core: model runs on the blocking pool never outnumber the cores.
    pub cpu: Semaphore,
    pub settings: Settings,
    /// Failed sign-ins slow their source down (counts in the store).
    pub login_throttle: LoginThrottle,
    /// Wakes idle job workers when a job is queued.
    pub job_queued: Notify,
    /// Raised at shutdown: workers stop claiming, running jobs park themselves as queued.
    pub shutting_down: AtomicBool,
    /// This process's name on the leases it takes (`pid…-random`).
    pub worker_id: String,
    /// Estimator artifacts parsed so far, by id (they never change once stored).
    pub estimators: crate::pipeline::EstimatorCache,
    /// API token id → the minute (`YYYY-MM-DDTHH:MM`) whose last use this process has written
    /// or is writing, so requests arriving together at a minute boundary write it once.
    pub token_minutes: Mutex<HashMap<i64, String>>,
    /// The HTTP client of webhook deliveries (its connections are reused).
    pub http: reqwest::Client,
    /// The fleet kept between its changes, with its indexes (`routes::fleet`).
    pub fleet: crate::fleet::snapshot::FleetCache,
    /// The last analyses of stored tests, for the test views' channels, steps and spectra
    /// (`routes::step_tests`).
    pub analyses: crate::pipeline::AnalysisCache,
}

impl AppState {
    pub fn new(db: Db, static_dir: PathBuf) -> Self {
        Self::with_settings(db, static_dir, Settings::default())
    }

    pub fn with_settings(db: Db, static_dir: PathBuf, settings: Settings) -> Self {
        let cores = thread::available_parallelism().map_or(1, |n| n.get());
        let login_throttle = LoginThrottle::new(settings.login_throttle.clone());
        let http = crate::alerts::webhook::client(&settings.alerts.extra_roots);
        Self(Arc::new(App {
            db,
            static_dir,
            cpu: Semaphore::new(cores),
            settings,
            login_throttle,
            job_queued: Notify::new(),
            shutting_down: AtomicBool::new(false),
            worker_id: format!(
                "pid{}-{}",
                std::process::id(),
                crate::auth::secret::random_hex(4)
            ),
            estimators: Mutex::new(HashMap::new()),
            token_minutes: Mutex::new(HashMap::new()),
            http,
            fleet: crate::fleet::snapshot::FleetCache::new(),
            analyses: crate::pipeline::AnalysisCache::new(),
        }))
    }
}

impl Deref for AppState {
    type Target = App;

    fn deref(&self) -> &App {
        &self.0
    }
}

impl crate::auth::AuthState for AppState {
    fn db(&self) -> &Db {
        &self.db
    }

    fn token_minutes(&self) -> &Mutex<HashMap<i64, String>> {
        &self.token_minutes
    }

    fn trusted_proxies(&self) -> &[ipnet::IpNet] {
        &self.settings.trusted_proxies
    }
}

impl FromRef<AppState> for Db {
    fn from_ref(state: &AppState) -> Self {
        state.db.clone()
    }
}

impl App {
    /// CPU work for a request or a job, on the blocking pool behind the CPU semaphore (so model
    /// runs never outnumber the cores). A panic in `f` is an internal error, not a lost worker.
    pub async fn on_cpu<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, crate::error::ApiError> {
        use crate::error::ApiError;
        let _permit = self
            .cpu
            .acquire()
            .await
            .map_err(|e| ApiError::Internal(e.into()))?;
        tokio::task::spawn_blocking(f)
            .await
            .map_err(|e| ApiError::Internal(anyhow::anyhow!("a computation panicked: {e}")))
    }
}
