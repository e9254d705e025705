//! `random-corner`: picks one of the four corners of the cloth mask's
//! outline (the mask pixels extreme along the two image diagonals, both
//! ways) and places uniformly at random inside the view. A floor: what a
//! policy that knows corners matter, and nothing else, achieves.

use web_time::Instant;

use foldsformer_sim::Task;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng as StdRng;

use crate::error::LabError;
use crate::policy::{Decision, Diagnostics, Policy, StepContext};

/// Random corner picks, random places; seeded per episode.
#[derive(Debug, Clone)]
pub struct RandomCorner {
    rng: StdRng,
}

impl Default for RandomCorner {
    fn default() -> Self {
        Self { rng: StdRng::seed_from_u64(0) }
    }
}

/// The four outline corners of a mask: the pixels that maximise u + v,
/// u - v, v - u and -u - v (ties: the first in row-major order).
pub fn mask_corners(mask: &[bool], width_px: u32) -> Option<[[f32; 2]; 4]> {
    let w = width_px as i64;
    let mut best = [(i64::MIN, [0.0f32; 2]); 4];
    let mut any = false;
    for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        any = true;
        let (u, v) = (k as i64 % w, k as i64 / w);
        for (slot, score) in [u + v, u - v, v - u, -u - v].into_iter().enumerate() {
            if score > best[slot].0 {
                best[slot] = (score, [u as f32, v as f32]);
            }
        }
    }
    any.then(|| best.map(|(_, p)| p))
}

impl Policy for RandomCorner {
    fn name(&self) -> String {
        "random-corner".to_string()
    }

    fn begin_episode(&mut self, _task: Task, seed: u64) {
        self.rng = StdRng::seed_from_u64(seed ^ 0x5EED_C0DE);
    }

    fn act(&mut self, ctx: &StepContext<'_>) -> Result<Decision, LabError> {
        let started = Instant::now();
        let obs = ctx.observation;
        let corners = mask_corners(obs.mask, obs.width_px).ok_or_else(|| LabError::Policy {
            policy: "random-corner".into(),
            step: ctx.step,
            why: "no cloth in view".into(),
        })?;
        let pick_px = corners[self.rng.random_range(0..4)];
        let w = obs.width_px as f32 - 1.0;
        let place_px = [self.rng.random_range(0.0..w), self.rng.random_range(0.0..w)];
        Ok(Decision {
            pick_px,
            place_px,
            world: None,
            diagnostics: Diagnostics { policy_ms: started.elapsed().as_secs_f64() * 1000.0, ..Diagnostics::default() },
        })
    }
}
