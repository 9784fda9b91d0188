//! The application state shared by every handler.

use std::{ops::Deref, path::PathBuf, sync::Arc, thread};

use axum::extract::FromRef;
use sqlx::SqlitePool;
use tokio::sync::Semaphore;

/// Cheap to clone: one `Arc` around everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState(pub Arc<App>);

/// What the service holds for its lifetime.
#[derive(Debug)]
pub struct App {
    /// The SQLite pool (migrated).
    pub db: SqlitePool,
    /// The folder served at `/` (frontend bundle and assets).
    pub static_dir: PathBuf,
    /// One permit per core: model runs on the blocking pool never outnumber the cores.
    pub cpu: Semaphore,
}

impl AppState {
    pub fn new(db: SqlitePool, static_dir: PathBuf) -> Self {
        let cores = thread::available_parallelism().map_or(1, |n| n.get());
        Self(Arc::new(App {
            db,
            static_dir,
            cpu: Semaphore::new(cores),
        }))
    }
}

impl Deref for AppState {
    type Target = App;

    fn deref(&self) -> &App {
        &self.0
    }
}

impl FromRef<AppState> for SqlitePool {
    fn from_ref(state: &AppState) -> Self {
        state.db.clone()
    }
}
