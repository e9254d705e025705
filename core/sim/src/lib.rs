//! The world of the Foldsformer workbench: cloth, solver, picker, camera and
//! rasteriser, keypoints and metrics. Pure computation: no files, no
//! network, no UI, no ML.
//!
//! ```
//! use foldsformer_sim::{Camera, ClothSpec, PickPlace, PickPlaceConfig, Renderer, Sim, SimConfig, keypoints};
//!
//! let mut sim = Sim::new(SimConfig::default(), &ClothSpec::square(20))?;
//! let kp = keypoints::grid_keypoints(sim.cloth()).unwrap();
//! let fold = PickPlace::new(kp[0].xy(), kp[1].xy()); // corner 0 onto corner 1
//! let report = foldsformer_sim::pick_and_place(&mut sim, &fold, &PickPlaceConfig::default())?;
//! assert_eq!(report.grasped, Some(0));
//! let frame = Renderer::new(Camera::default()).render(sim.cloth());
//! assert!(frame.mask_area_px() > 0);
//! # Ok::<(), foldsformer_sim::SimError>(())
//! ```

pub mod camera;
pub mod cloth;
pub mod collision;
pub mod config;
pub mod error;
pub mod garment;
pub mod keypoints;
pub mod metrics;
pub mod picker;
pub mod pinhole;
pub mod pose;
pub mod render;
pub mod sim;
mod solver;
mod state_bytes;
pub mod task;
pub mod topology;

pub use camera::Camera;
pub use cloth::{Cloth, ClothShape, ClothSpec, GridDims};
pub use config::SimConfig;
pub use error::SimError;
pub use garment::{Garment, Outline};
pub use picker::{
    PickPlace, PickPlaceConfig, PickPlaceReport, PickerFrame, PixelAction, pick_and_place, pick_and_place_with,
};
pub use pinhole::{DepthFrame, Intrinsics, Pinhole};
pub use pose::Labelling;
pub use render::{Frame, Renderer};
pub use sim::{FrameReport, Grasp, Sim, SimStats, SolverState};
pub use task::{ClothKind, Demonstrator, Task};
