//! jostle in the browser: the library's simulation and renderer on
//! WebGPU, behind a static page (`www/`, built by `scripts/web.sh`).
//!
//! - [`query`]: the page's settings from its address (native, tested
//!   with `cargo test -p jostle-web`).
//! - `app` (wasm32 only): the page's `App`, exported through
//!   wasm-bindgen: device, canvas, engine, renderer, and the frame loop's
//!   entry points.
//! - `files` (wasm32 only): `ParticleFile`, a particle file from the
//!   browser's `File`, indexed and read range by range
//!   (`jostle::io::chunks`).

pub mod query;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod files;

#[cfg(target_arch = "wasm32")]
pub use app::App;
#[cfg(target_arch = "wasm32")]
pub use files::{FileFrame, ParticleFile};

/// A message as the JavaScript error value the page's entry points throw
/// (used by `app` and `files`, so neither imports the other for it).
#[cfg(target_arch = "wasm32")]
pub(crate) fn js(e: impl std::fmt::Display) -> wasm_bindgen::JsValue {
    wasm_bindgen::JsValue::from_str(&e.to_string())
}

/// Called once when the module loads: panics go to the console with their
/// message instead of "unreachable executed".
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen(start)]
pub fn init() {
    console_error_panic_hook::set_once();
}
