//! `foldsformer`: the learned policy. It sees the depth image, its cloth
//! mask and the demonstration's sub-goal frames, never the simulator's
//! state, and reports its heatmaps (and, if asked, its attention).

use std::sync::Arc;
use web_time::Instant;

use foldsformer_policy::{
    BlockAttention, Foldsformer, GoalCache, Motion, Variant, infer_views, place_on_cloth, refine_peak,
};
use foldsformer_sim::Task;

use crate::attention::{AttentionWeights, BlockWeights, Head};
use crate::demonstration::Demonstration;
use crate::error::LabError;
use crate::policy::{Decision, Diagnostics, NamedMap, Observation, Policy, StepContext};
use crate::reading::Reading;

/// Where a learned policy's place may go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlaceRule {
    /// The place heatmap's maximum anywhere in the image (SPEC section 9,
    /// the paper's).
    #[default]
    Anywhere,
    /// Its maximum over the pixels that cover cloth (ours; every task's
    /// expert places on the cloth).
    OnCloth,
}

/// A trained network as a policy.
#[derive(Debug, Clone)]
pub struct Learned {
    model: Arc<Foldsformer>,
    name: String,
    /// Also report the attention maps (slower).
    pub capture_attention: bool,
    /// How the heatmaps are read (`set_reading`); the paper's by default.
    reading: Reading,
    /// Where the place may go (of `reading`).
    place: PlaceRule,
    /// Read the place heatmap's peak to a fraction of a network pixel
    /// (`foldsformer_policy::refine_peak`; ours, not the paper's).
    subpixel_place: bool,
    /// The views of the observation whose heatmaps are averaged
    /// (`foldsformer_policy::infer_views`; of `reading`).
    views: Vec<Motion>,
    /// The demonstration's encoding, kept between steps and episodes (it
    /// does not change; the output is the same as without it).
    cache: GoalCache,
    /// `--views quarter`'s or `canonical`'s motion (`Views::episode_motion`),
    /// chosen on the episode's first observation (the flat cloth) and kept
    /// to its end, at the camera's pixels; `None` until then.
    turn: Option<Motion>,
}

impl Learned {
    /// The policy of `model`, reported as `name` (for example the checkpoint's folder).
    pub fn new(model: Arc<Foldsformer>, name: impl Into<String>) -> Self {
        Self {
            model,
            name: name.into(),
            capture_attention: false,
            reading: Reading::default(),
            place: PlaceRule::Anywhere,
            subpixel_place: false,
            views: vec![Motion::IDENTITY],
            cache: GoalCache::new(),
            turn: None,
        }
    }

    /// The motion `--views quarter` or `canonical` chose on this episode's
    /// first view and keeps to its end; `None` before that, and for the
    /// readings that keep none.
    pub fn kept_motion(&self) -> Option<Motion> {
        self.turn
    }

    /// Reads the heatmaps as `reading` says from now on.
    pub fn set_reading(&mut self, reading: Reading) {
        self.reading = reading;
        self.place = reading.place.rule();
        self.subpixel_place = reading.place.subpixel();
        self.views = reading.views.motions(self.model.config());
        // `Quarter`'s and `Canonical`'s motion is chosen again on the next observation.
        self.turn = None;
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

    fn begin_episode(&mut self, _task: Task, _seed: u64) {
        self.turn = None;
    }

    fn reading(&self) -> Option<Reading> {
        Some(self.reading)
    }

    fn act(&mut self, ctx: &StepContext<'_>) -> Result<Decision, LabError> {
        self.decide(ctx.step, &ctx.observation, ctx.demonstration)
    }
}

impl Learned {
    /// The decision at `step` (0-based) on `observation`, prompted by
    /// `demo`: what `act` does, with no simulator behind the view (a real
    /// capture's, say).
    pub fn decide(
        &mut self,
        step: usize,
        observation: &Observation<'_>,
        demo: &Demonstration,
    ) -> Result<Decision, LabError> {
        let started = Instant::now();
        let fail = |why: String| LabError::Policy { policy: self.name.clone(), step, why };
        if demo.width_px != observation.width_px {
            return Err(fail(format!(
                "the demonstration's frames are {} px, the camera's {} px",
                demo.width_px, observation.width_px
            )));
        }
        // Which demonstration frames are the sub-goals.
        let frames: Vec<usize> = if self.model.config().variant == Variant::GoalConditioned {
            // One sub-goal at a time: the state after this step's action.
            vec![(step + 1).min(demo.frames_m.len().saturating_sub(1))]
        } else {
            demo.validate().map_err(|e| fail(e.to_string()))?;
            demo.task.subgoal_frames().to_vec()
        };
        let goals: Vec<&[f32]> = frames.iter().map(|&k| demo.frames_m[k].as_slice()).collect();
        let src = observation.width_px as usize;
        let obs = observation;
        // Garments are never moved: they have no symmetry that makes a
        // turned picture one the network knows (the demonstration's task
        // is the episode's, whoever calls).
        let garment = matches!(demo.task.cloth_kind(), foldsformer_sim::ClothKind::Garment(_));
        // Chosen on the flat cloth of step 1 only: a reading switched on
        // mid-episode (the workbench's menu) reads the view as seen until
        // the next episode, never measuring a folded cloth.
        let reading = self.reading.views;
        let motion = match self.turn {
            _ if !reading.keeps_a_motion() => None,
            Some(kept) if step > 0 => Some(kept),
            _ if step > 0 || garment => Some(Motion::IDENTITY),
            _ => reading.episode_motion(obs.mask, src),
        };
        self.turn = motion;
        let turned: [Motion; 1];
        let views: &[Motion] = match motion {
            // The network reads the observation at its own pixels.
            Some(motion) => {
                turned = [motion.resized(src, self.model.config().img_px)];
                &turned
            }
            None => &self.views,
        };
        let out = infer_views(
            &self.model,
            &mut self.cache,
            obs.depth_m,
            &goals,
            obs.mask,
            src,
            self.capture_attention,
            views,
        )
        .map_err(|e| fail(e.to_string()))?;
        let n = out.heatmap_px;
        let weights = match &out.attention {
            Some(blocks) => {
                let cfg = self.model.config();
                Some(Arc::new(attention_weights(blocks, cfg.heads, cfg.grid(), frames).map_err(&fail)?))
            }
            None => None,
        };
        // For archives and streams: per block, the mean cross-attention to each sub-goal.
        let mut attention = Vec::new();
        if let Some(w) = &weights {
            let g = w.grid as u32;
            for b in 0..w.blocks.len() {
                for s in 0..w.subgoals {
                    if let Some(values) = w.cross_map(b, Head::Mean, s) {
                        attention.push(NamedMap {
                            name: format!("block{b}/mean/cross/subgoal{s}"),
                            width: g,
                            height: g,
                            values,
                        });
                    }
                }
            }
        }
        let place_px = match self.place {
            PlaceRule::Anywhere => out.place_px,
            PlaceRule::OnCloth => place_on_cloth(&out.place_heatmap, n, obs.mask, src).unwrap_or(out.place_px),
        };
        let place_px = if self.subpixel_place { refine_peak(&out.place_heatmap, n, src, place_px) } else { place_px };
        Ok(Decision {
            pick_px: out.pick_px,
            place_px,
            world: None,
            diagnostics: Diagnostics {
                pick_heatmap: Some(to_image(&out.pick_heatmap, n, src)),
                place_heatmap: Some(to_image(&out.place_heatmap, n, src)),
                attention,
                weights,
                policy_ms: started.elapsed().as_secs_f64() * 1000.0,
            },
        })
    }
}

/// The network's captured tensors (batch 1) as plain weights: the
/// observation's space attention, the time self-attention and the
/// cross-attention of every block.
fn attention_weights(
    blocks: &[BlockAttention],
    heads: usize,
    grid: usize,
    frames: Vec<usize>,
) -> Result<AttentionWeights, String> {
    let flat = |t: &candle_core::Tensor| t.flatten_all().and_then(|t| t.to_vec1::<f32>()).map_err(|e| e.to_string());
    let blocks = blocks
        .iter()
        .map(|b| {
            // space [1, F, H, P, P]: frame 0 is the observation.
            let space = b.space.narrow(1, 0, 1).map_err(|e| e.to_string()).and_then(|t| flat(&t))?;
            Ok(BlockWeights {
                space,
                time: b.time.as_ref().map(flat).transpose()?,
                cross: b.cross.as_ref().map(flat).transpose()?,
            })
        })
        .collect::<Result<_, String>>()?;
    Ok(AttentionWeights { heads, grid, subgoals: frames.len(), frames, blocks })
}
