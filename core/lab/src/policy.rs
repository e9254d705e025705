//! The `Policy` trait: from an observation and a general demonstration to
//! one pick-and-place, with what the policy wants to show about its choice.

use std::sync::Arc;

use foldsformer_sim::{Camera, PickPlace, Sim, Task};
use serde::{Deserialize, Serialize};

use crate::attention::AttentionWeights;
use crate::demonstration::Demonstration;
use crate::error::LabError;

/// What the camera shows now.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Depth image (m), row-major, `width_px` x `width_px`.
    pub depth_m: &'a [f32],
    /// Cloth mask, same layout.
    pub mask: &'a [bool],
    /// Image width and height (px).
    pub width_px: u32,
}

/// Everything a policy may read at one step.
pub struct StepContext<'a> {
    /// The step (0-based).
    pub step: usize,
    /// The current view.
    pub observation: Observation<'a>,
    /// The general demonstration that says what to do.
    pub demonstration: &'a Demonstration,
    /// The camera the pixels belong to.
    pub camera: &'a Camera,
    /// The simulator's true state. Only privileged policies (`oracle`) may
    /// read it; a learned policy never does.
    pub privileged: &'a Sim,
}

/// A named 2-D map for people to look at (a heatmap, an attention map).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedMap {
    /// For example `block3/head5/space`.
    pub name: String,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major values.
    pub values: Vec<f32>,
}

/// What a policy reports beside its action.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Pick heatmap as probabilities, image-sized, if the policy has one.
    pub pick_heatmap: Option<Vec<f32>>,
    /// Place heatmap as probabilities.
    pub place_heatmap: Option<Vec<f32>>,
    /// Attention maps, if asked for (the mean cross-attention to each
    /// sub-goal per block: what archives and Rerun streams keep).
    pub attention: Vec<NamedMap>,
    /// Every block's attention weights, if asked for (what the workbench's
    /// Attention panel reads; not archived).
    #[serde(skip)]
    pub weights: Option<Arc<AttentionWeights>>,
    /// Time the policy took to decide (ms).
    pub policy_ms: f64,
}

/// One decision.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Pick pixel (column, row).
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// The exact table-frame action, for privileged policies that know it;
    /// when given it is executed instead of the pixels' back-projection.
    pub world: Option<PickPlace>,
    /// What the policy wants to show.
    pub diagnostics: Diagnostics,
}

/// A folding policy.
pub trait Policy {
    /// The name used in reports, for example `oracle`.
    fn name(&self) -> String;

    /// Called before the first step of each episode, with the episode's seed.
    fn begin_episode(&mut self, task: Task, seed: u64);

    /// The next pick-and-place.
    fn act(&mut self, ctx: &StepContext<'_>) -> Result<Decision, LabError>;

    /// How a network's heatmaps are read; `None` for a policy without one.
    fn reading(&self) -> Option<crate::Reading> {
        None
    }
}

/// The pixel that sees the table-frame point (x, y), found by following
/// the depth image (two fixed-point steps from the table's depth).
pub fn pixel_of(camera: &Camera, depth_m: &[f32], xy: nalgebra::Vector2<f32>) -> [f32; 2] {
    let mut depth = camera.height_m;
    let mut uv = camera.pixel_from_world(nalgebra::Vector3::new(xy.x, xy.y, camera.height_m - depth));
    for _ in 0..2 {
        if let Some((u, v)) = camera.pixel_index(uv) {
            depth = depth_m[(v * camera.width_px + u) as usize];
        }
        uv = camera.pixel_from_world(nalgebra::Vector3::new(xy.x, xy.y, camera.height_m - depth));
    }
    [uv.x, uv.y]
}
