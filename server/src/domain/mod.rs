//! Values parsed once at the edge: whatever passes a handler's first lines is one of these, never
//! a raw string.

pub mod role;
pub mod serial;
pub mod time;

pub use role::Role;
pub use serial::Serial;
