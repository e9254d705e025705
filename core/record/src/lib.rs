//! Episodes on disk: general demonstrations (interim PNG + JSON format),
//! image files. The MCAP archives and Rerun streams of the recording issue
//! will live here too.

pub mod archive;
pub mod capture;
pub mod checkpoint;
pub mod dataset;
pub mod demo;
pub mod error;
pub mod eval_run;
pub mod files;
pub mod images;
#[cfg(not(target_arch = "wasm32"))]
pub mod plot;
pub mod ros2;
pub mod training_data;

pub use demo::{Authored, authored_bytes, make_demo, make_demo_observed, read_demo, write_authored};
pub use error::RecordError;
