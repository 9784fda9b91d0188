//! Who is asking, and may they: passwords (argon2), session cookies and bearer tokens, the
//! role extractors every handler names, the sign-in throttle and the client address it keys on.
//!
//! A handler that takes `Authorized<Upload>` runs only for a user whose role [`Upload`] allows;
//! the others get 401 (nobody signed in) or 403. The access matrix of the API is therefore the
//! handlers' signatures; [`crate::routes::ACCESS`] states it as data, and a test walks it.

pub mod access;
pub mod client_addr;
pub mod extract;
pub mod password;
pub mod rate_limit;
pub mod secret;

pub use access::{
    Access, Admin, Alerts, CreatePumps, EditPumps, Engineering, Export, Upload, View,
};
pub use extract::{Authorized, CurrentUser, SESSION_COOKIE};

use std::{collections::HashMap, sync::Mutex};

use crate::db::Db;

/// What the extractors ([`CurrentUser`], [`Authorized`], [`client_addr::ClientAddr`]) read of
/// the application state. The state implements it, so that `auth` sits below the state that
/// holds its throttle and settings.
pub trait AuthState: Send + Sync {
    /// The store.
    fn db(&self) -> &Db;
    /// API token id → the minute whose last use this process has written or is writing.
    fn token_minutes(&self) -> &Mutex<HashMap<i64, String>>;
    /// Peers whose forwarding headers name the client (`--trusted-proxy`).
    fn trusted_proxies(&self) -> &[ipnet::IpNet];
}
