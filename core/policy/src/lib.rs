//! Foldsformer in candle: the space-time attention network of Mo et al.
//! (IEEE RA-L 2022), its ablations and its attention maps. It sees depth
//! images and pixels, never the simulator.

pub mod config;
pub mod device;
pub mod error;
pub mod fused;
pub mod inference;
pub mod init;
pub mod layers;
pub mod model;
pub mod train;
pub mod upsample;

pub use config::{FoldsformerConfig, Variant};
pub use device::{device_name, parse_device};
pub use error::PolicyError;
pub use inference::{
    GoalCache, Inference, Preprocess, infer, infer_cached, infer_views, patch_views, place_on_cloth, refine_peak,
    tta_views, wide_views,
};
pub use model::{BlockAttention, Foldsformer, GoalEncoding, Output};
pub use train::augment::Motion;
