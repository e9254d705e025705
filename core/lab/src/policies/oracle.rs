//! `oracle`: the task's scripted demonstrator, privileged. It reads the
//! true particle state, so it scores 0 mm by construction: a check of the
//! protocol, not a baseline.

use web_time::Instant;

use foldsformer_sim::{Demonstrator, Task};

use crate::error::LabError;
use crate::policy::{Decision, Diagnostics, Policy, StepContext, pixel_of};

/// The scripted expert as a policy.
#[derive(Debug, Clone, Default)]
pub struct Oracle {
    expert: Option<Demonstrator>,
}

impl Policy for Oracle {
    fn name(&self) -> String {
        "oracle".to_string()
    }

    fn begin_episode(&mut self, task: Task, _seed: u64) {
        self.expert = Some(Demonstrator::new(task));
    }

    fn act(&mut self, ctx: &StepContext<'_>) -> Result<Decision, LabError> {
        let started = Instant::now();
        let expert = self.expert.as_mut().ok_or_else(|| LabError::Policy {
            policy: "oracle".into(),
            step: ctx.step,
            why: "begin_episode was not called".into(),
        })?;
        let action = expert.action(ctx.step, ctx.privileged)?;
        let depth = ctx.observation.depth_m;
        let pick = nalgebra::Vector2::new(action.pick_m[0], action.pick_m[1]);
        let place = nalgebra::Vector2::new(action.place_m[0], action.place_m[1]);
        Ok(Decision {
            pick_px: pixel_of(ctx.camera, depth, pick),
            place_px: pixel_of(ctx.camera, depth, place),
            world: Some(action),
            diagnostics: Diagnostics { policy_ms: started.elapsed().as_secs_f64() * 1000.0, ..Diagnostics::default() },
        })
    }
}
