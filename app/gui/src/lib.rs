//! The workbench window (`foldsformer gui`): lay a cloth out, author a
//! general demonstration by clicking pick and place points, load a
//! checkpoint and step it, seeing its heatmaps and each particle's error.
//! The simulator and the network run on a worker thread (`session`; in
//! the browser, between frames); the panels only draw what it reports.

pub mod app;
pub mod attention;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
pub mod browser;
pub mod capture_view;
#[cfg(target_arch = "wasm32")]
mod download;
pub mod drop;
pub mod images;
pub mod oblique;
pub mod recording;
pub mod session;

pub use app::Workbench;
#[cfg(not(target_arch = "wasm32"))]
pub use app::run_native;
