//! Settings for `pumpwatch serve`, read from the command line.

use std::{net::SocketAddr, path::PathBuf};

/// Options of `pumpwatch serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on (port 0 picks a free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,

    /// SQLite database URL; the file is created, and migrated, at start.
    #[arg(long, default_value = "sqlite:pumpwatch.db")]
    pub database: String,

    /// Folder served at `/`: `index.html`, `style.css` and the frontend bundle in `pkg/`.
    #[arg(long, default_value = "static")]
    pub static_dir: PathBuf,
}
