//! On-policy trajectories: DAgger's relabelling (Ross, Gordon and Bagnell,
//! AISTATS 2011). A policy folds the cloth of expert trajectory `index`
//! (the same seeded draw as `datagen::expert_trajectory`), prompted by the
//! general demonstration as in the evaluation; every observation it meets
//! is labelled with the action the task's demonstrator would take from it
//! at that step.
//!
//! Expert data only shows the states the expert passes through. Once a
//! policy's place is a few millimetres off, its next observation is one no
//! training sample showed; these trajectories are made of exactly such
//! states, each with the expert's answer.
//!
//! The labels are the demonstrator's script read on the cloth as it is
//! (SPEC section 5): Double Triangle, Double Straight and Corners Edges
//! Inward read the corners where they are now, All Corners Inward the
//! corners and centre of the flat start.

use foldsformer_sim::{Demonstrator, Frame, Sim, Task};
use nalgebra::Vector2;

use crate::datagen::{OnPolicyRun, RandomPlan, Trajectory, TrajectoryAction, random_cloth, trajectory_rng};
use crate::demonstration::Demonstration;
use crate::episode::{EpisodeConfig, EpisodeObserver, Setup, StepRecord, run_episode_observed};
use crate::error::{LabError, ObserverError};
use crate::policy::{Policy, pixel_of};

/// On-policy trajectory `index` of task `task` in a run seeded `seed`:
/// `policy` acts; `actions` holds the demonstrator's labels and
/// `on_policy` what the policy executed.
pub fn on_policy_trajectory(
    task: Task,
    seed: u64,
    index: u64,
    plan: &RandomPlan,
    setup: &Setup,
    policy: &mut dyn Policy,
    demonstration: &Demonstration,
) -> Result<Trajectory, LabError> {
    let mut rng = trajectory_rng(seed, index);
    let cloth = random_cloth(&mut rng, task.cloth_kind(), plan, &setup.sim, setup.camera)?;
    let config = EpisodeConfig { cloth: cloth.clone(), seed: index };
    let mut relabel = Relabel {
        task,
        expert: Demonstrator::with_labelling(task, plan.labels),
        setup,
        traj: Trajectory {
            task: Some(task),
            cloth,
            width_px: setup.camera.width_px,
            depth_m: Vec::new(),
            masks: Vec::new(),
            rgb: Vec::new(),
            positions: Vec::new(),
            actions: Vec::new(),
            on_policy: Some(OnPolicyRun { policy: policy.name(), executed: Vec::new() }),
        },
    };
    run_episode_observed(task, &config, policy, demonstration, setup, &mut relabel)?;
    Ok(relabel.traj)
}

/// Keeps every observation and labels it with the demonstrator's action.
struct Relabel<'a> {
    task: Task,
    expert: Demonstrator,
    setup: &'a Setup,
    traj: Trajectory,
}

impl Relabel<'_> {
    /// Keeps the view and state `sim` / `frame`, and labels it as step `step`
    /// if the task has one.
    fn observe(&mut self, step: usize, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        self.traj.depth_m.push(frame.depth_m.clone());
        self.traj.masks.push(frame.mask.clone());
        self.traj.rgb.push(frame.rgb.clone());
        self.traj.positions.push(sim.cloth().positions.clone());
        if step < self.task.steps() {
            let action = self
                .expert
                .action(step, sim)
                .map_err(|e| ObserverError::new("relabel", format!("the demonstrator at step {step}: {e}")))?;
            let px = |p: [f32; 2]| pixel_of(&self.setup.camera, &frame.depth_m, Vector2::new(p[0], p[1]));
            let label =
                TrajectoryAction { pick_px: px(action.pick_m), place_px: px(action.place_m), action, grasped: None };
            self.traj.actions.push(label);
        }
        Ok(())
    }
}

impl EpisodeObserver for Relabel<'_> {
    fn start(&mut self, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        self.observe(0, sim, frame)
    }

    fn step(&mut self, step: usize, record: &StepRecord, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        if let Some(run) = &mut self.traj.on_policy {
            run.executed.push(TrajectoryAction {
                pick_px: record.pick_px,
                place_px: record.place_px,
                action: record.action,
                grasped: record.grasped,
            });
        }
        self.observe(step + 1, sim, frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::datagen::expert_trajectory;
    use crate::policies::{Oracle, RandomCorner};
    use foldsformer_sim::ClothSpec;

    fn small() -> RandomPlan {
        RandomPlan { min_side: 14, max_side: 16, rotate_deg: [-15.0, 75.0], ..RandomPlan::default() }
    }

    /// Episode `index` of seed 7 on a small cloth: `policy`'s relabelled
    /// run beside the expert's own trajectory.
    fn both(task: Task, index: u64, policy: &mut dyn Policy) -> (Trajectory, Trajectory) {
        let setup = Setup::default();
        let demo = Demonstration::record(task, &ClothSpec::square(16), &setup.sim, &setup.pick, setup.camera).unwrap();
        let on = on_policy_trajectory(task, 7, index, &small(), &setup, policy, &demo).unwrap();
        let expert = expert_trajectory(task, 7, index, &small(), &setup.sim, &setup.pick, setup.camera).unwrap();
        (on, expert)
    }

    /// The expert acting on-policy is the expert's own trajectory: the same
    /// cloth, the same states, and labels equal to what it executed.
    #[test]
    fn relabelling_the_experts_own_run_gives_the_expert_trajectory() {
        let task = Task::AllCornersInward;
        let (on, expert) = both(task, 3, &mut Oracle::default());
        assert_eq!(on.cloth, expert.cloth);
        assert_eq!(on.depth_m.len(), task.steps() + 1);
        assert_eq!(on.actions.len(), task.steps());
        assert_eq!(on.positions, expert.positions, "the oracle's run is the expert's");
        let run = on.on_policy.as_ref().unwrap();
        assert_eq!(run.policy, "oracle");
        for (k, ((label, done), theirs)) in on.actions.iter().zip(&run.executed).zip(&expert.actions).enumerate() {
            assert_eq!(label.action, done.action, "step {k}: the label is what the oracle did");
            assert_eq!(label.action, theirs.action, "step {k}");
            assert_eq!(label.pick_px, theirs.pick_px, "step {k}");
            assert_eq!(label.place_px, theirs.place_px, "step {k}");
        }
    }

    /// Another policy's states get the expert's answer from where that
    /// policy left the cloth, not the policy's own action.
    #[test]
    fn a_random_policys_states_are_labelled_with_the_experts_action_from_them() {
        let task = Task::DoubleTriangle;
        let (on, expert) = both(task, 1, &mut RandomCorner::default());
        let run = on.on_policy.as_ref().unwrap();
        // Step 0 starts from the same flat cloth: the expert's first action.
        assert_eq!(on.positions[0], expert.positions[0]);
        assert_eq!(on.actions[0].action, expert.actions[0].action);
        // After a random action the state is not the expert's, and the
        // label is the demonstrator's step 1 read on it (pick corner 3,
        // place on corner 0, where they are now).
        assert_ne!(run.executed[0].action, on.actions[0].action, "random-corner did what the expert does");
        assert_ne!(on.positions[1], expert.positions[1]);
        let mut sim = Sim::new(Setup::default().sim, &on.cloth).unwrap();
        sim.set_positions(&on.positions[1]).unwrap();
        let mut fresh = Demonstrator::new(task);
        assert_eq!(fresh.action(1, &sim).unwrap(), on.actions[1].action);
        assert_ne!(on.actions[1].action, expert.actions[1].action);
    }
}
