//! `replay`: repeats the demonstration's own pixel actions, step by step,
//! without adapting them. On the demonstration's own cloth it folds as the
//! demonstrator did; on another size or pose it shows what that change does.

use web_time::Instant;

use foldsformer_sim::Task;

use crate::error::LabError;
use crate::policy::{Decision, Diagnostics, Policy, StepContext};

/// The demonstration's actions, replayed.
#[derive(Debug, Clone, Copy, Default)]
pub struct Replay;

impl Policy for Replay {
    fn name(&self) -> String {
        "replay".to_string()
    }

    fn begin_episode(&mut self, _task: Task, _seed: u64) {}

    fn act(&mut self, ctx: &StepContext<'_>) -> Result<Decision, LabError> {
        let started = Instant::now();
        let a = ctx.demonstration.actions.get(ctx.step).ok_or_else(|| LabError::Policy {
            policy: "replay".into(),
            step: ctx.step,
            why: format!("the demonstration has only {} actions", ctx.demonstration.actions.len()),
        })?;
        Ok(Decision {
            pick_px: a.pick_px,
            place_px: a.place_px,
            world: None,
            diagnostics: Diagnostics { policy_ms: started.elapsed().as_secs_f64() * 1000.0, ..Diagnostics::default() },
        })
    }
}
