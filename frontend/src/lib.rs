//! PumpWatch in the browser: a client-side Leptos app talking to the `pumpwatch` server's JSON API.
//!
//! `api` (wire types and the typed client), `chart` (axis ranges, unit conversion, summaries) and
//! `input` (form parsing) are plain Rust, unit-tested natively; the rest is UI and exists only on `wasm32`.

pub mod api;
pub mod chart;
pub mod input;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod components;
#[cfg(target_arch = "wasm32")]
mod pages;

/// The entry point: wasm-bindgen calls it when `pkg/frontend.js` initialises the module.
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen(start)]
pub fn main() {
    console_error_panic_hook::set_once();
    leptos::mount::mount_to_body(app::App);
}
