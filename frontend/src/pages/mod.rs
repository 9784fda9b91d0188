//! One module per page.

pub mod simulate;
