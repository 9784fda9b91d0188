//! PumpWatch in the browser: a client-side Leptos app on the `pumpwatch` server's JSON API.
//!
//! `api` (the paths and, on wasm32, the typed client over the shared [`pumpwatch_wire`] bodies),
//! `units` (the user's display units), `blocks` (the read options and texts of a file of
//! several blocks of rows), `chart` (axis ranges, ticks, dates) and `input` (form
//! parsing) are plain Rust, unit-tested natively; the pages and components exist only on
//! `wasm32`. No business maths here: estimates, trends and statuses come from the server, which
//! computes them with the core.

pub mod api;
pub mod blocks;
pub mod chart;
pub mod fleet_view;
pub mod input;
pub mod read_choice;
pub mod units;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod components;
#[cfg(target_arch = "wasm32")]
mod pages;
#[cfg(target_arch = "wasm32")]
mod session;

/// The entry point: wasm-bindgen calls it when `pkg/frontend.js` initialises the module.
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen(start)]
pub fn main() {
    console_error_panic_hook::set_once();
    leptos::mount::mount_to_body(app::App);
}
