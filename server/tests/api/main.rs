//! The server over real HTTP on a real SQLite file: one test binary, one module per resource.

mod health;
mod helpers;
mod simulate;
mod static_files;
