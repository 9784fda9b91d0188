//! The four roles: defined with the API's bodies (`pumpwatch_wire::auth`), so the browser
//! offers what the server allows.

pub use pumpwatch_wire::auth::Role;
