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
