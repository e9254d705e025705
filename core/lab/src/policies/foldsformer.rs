//! `foldsformer`: the learned policy. It sees the depth image, its cloth
//! mask and the demonstration's sub-goal frames, never the simulator's
//! state, and reports its heatmaps (and, if asked, its attention).

use std::sync::Arc;
use std::time::Instant;

use foldsformer_policy::{Foldsformer, GoalCache, Variant, infer_cached};
use foldsformer_sim::Task;

use crate::error::LabError;
use crate::policy::{Decision, Diagnostics, NamedMap, Policy, StepContext};

/// A trained network as a policy.
#[derive(Debug, Clone)]
pub struct Learned {
    model: Arc<Foldsformer>,
    name: String,
    /// Also report the attention maps (slower).
    pub capture_attention: bool,
    /// The demonstration's encoding, kept between steps and episodes (it
    /// does not change; the output is the same as without it).
    cache: GoalCache,
}

impl Learned {
    /// The policy of `model`, reported as `name` (for example the checkpoint's folder).
    pub fn new(model: Arc<Foldsformer>, name: impl Into<String>) -> Self {
        Self { model, name: name.into(), capture_attention: false, cache: GoalCache::new() }
    }
}

/// A network-resolution map at `src` px, by repeating pixels (the network's
/// sizes divide the camera's).
fn to_image(map: &[f32], n: usize, src: usize) -> Vec<f32> {
    if n == src || !src.is_multiple_of(n) {
        return map.to_vec();
    }
    let k = src / n;
    (0..src * src).map(|i| map[(i / src / k) * n + (i % src) / k]).collect()
}

impl Policy for Learned {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn begin_episode(&mut self, _task: Task, _seed: u64) {}

    fn act(&mut self, ctx: &StepContext<'_>) -> Result<Decision, LabError> {
        let started = Instant::now();
        let fail = |why: String| LabError::Policy { policy: self.name.clone(), step: ctx.step, why };
        let demo = ctx.demonstration;
        if demo.width_px != ctx.observation.width_px {
            return Err(fail(format!(
                "the demonstration's frames are {} px, the camera's {} px",
                demo.width_px, ctx.observation.width_px
            )));
        }
        let goals: Vec<&[f32]> = if self.model.config().variant == Variant::GoalConditioned {
            // One sub-goal at a time: the state after this step's action.
            let k = (ctx.step + 1).min(demo.frames_m.len().saturating_sub(1));
            vec![demo.frames_m[k].as_slice()]
        } else {
            demo.subgoals().map_err(|e| fail(e.to_string()))?.to_vec()
        };
        let src = ctx.observation.width_px as usize;
        let obs = &ctx.observation;
        let out =
            infer_cached(&self.model, &mut self.cache, obs.depth_m, &goals, obs.mask, src, self.capture_attention)
                .map_err(|e| fail(e.to_string()))?;
        let n = out.heatmap_px;
        let mut attention = Vec::new();
        if let Some(blocks) = &out.attention {
            for (b, block) in blocks.iter().enumerate() {
                if let Some(cross) = &block.cross {
                    // [1, P, heads, S] -> mean over heads: one map per sub-goal.
                    if let Ok(mean) = cross.mean(2).and_then(|m| m.squeeze(0)).and_then(|m| m.to_vec2::<f32>()) {
                        let g = self.model.config().grid();
                        for s in 0..mean.first().map_or(0, Vec::len) {
                            attention.push(NamedMap {
                                name: format!("block{b}/mean/cross/subgoal{s}"),
                                width: g as u32,
                                height: g as u32,
                                values: mean.iter().map(|row| row[s]).collect(),
                            });
                        }
                    }
                }
            }
        }
        Ok(Decision {
            pick_px: out.pick_px,
            place_px: out.place_px,
            world: None,
            diagnostics: Diagnostics {
                pick_heatmap: Some(to_image(&out.pick_heatmap, n, src)),
                place_heatmap: Some(to_image(&out.place_heatmap, n, src)),
                attention,
                policy_ms: started.elapsed().as_secs_f64() * 1000.0,
            },
        })
    }
}
