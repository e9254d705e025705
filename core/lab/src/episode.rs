//! Episodes: a policy folding one cloth closed loop for the task's step
//! count, with everything that happened recorded.

use foldsformer_sim::{
    Camera, ClothSpec, Demonstrator, Frame, PickPlace, PickPlaceConfig, Renderer, Sim, SimConfig, Task, pick_and_place,
};
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::demonstration::Demonstration;
use crate::error::LabError;
use crate::policy::{Diagnostics, Observation, Policy, StepContext};

/// The simulator, picker and camera every episode of a run shares.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Setup {
    /// Solver parameters.
    pub sim: SimConfig,
    /// Picker parameters.
    pub pick: PickPlaceConfig,
    /// The camera.
    pub camera: Camera,
}

/// One cloth to fold: its shape and pose, and the seed of any randomness
/// the policy uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeConfig {
    /// The cloth, flat on the table.
    pub cloth: ClothSpec,
    /// Seed for the policy's random draws.
    pub seed: u64,
}

/// What happened at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Depth the policy saw (m).
    pub observation_depth_m: Vec<f32>,
    /// Pick pixel chosen.
    pub pick_px: [f32; 2],
    /// Place pixel chosen.
    pub place_px: [f32; 2],
    /// The action executed on the table (m).
    pub action: PickPlace,
    /// The grasped particle, or `None` for a miss.
    pub grasped: Option<usize>,
    /// Frames the pick-and-place simulated.
    pub frames: u32,
    /// Particle positions after the action (m).
    pub positions_after: Vec<Vector3<f32>>,
    /// What the view and the cloth look like after the action.
    pub metrics: StepMetrics,
    /// What the policy reported.
    pub diagnostics: Diagnostics,
}

/// Cheap measures of the cloth after a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Cloth pixels in the view.
    pub mask_area_px: usize,
    /// Height of the highest particle above the table (m): about 5 mm per
    /// layer plus 11.25 mm per layer above the first.
    pub max_height_m: f32,
    /// Whether the cloth settled before the picker's cap.
    pub settled: bool,
}

impl StepMetrics {
    /// The measures of `sim` seen as `frame`, after an action that `settled` or not.
    pub fn measure(sim: &Sim, frame: &Frame, settled: bool) -> Self {
        Self {
            mask_area_px: frame.mask_area_px(),
            max_height_m: sim.cloth().positions.iter().map(|p| p.z).fold(0.0, f32::max),
            settled,
        }
    }
}

/// A whole episode.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The task.
    pub task: Task,
    /// The cloth and seed.
    pub config: EpisodeConfig,
    /// The policy's name.
    pub policy: String,
    /// Every step.
    pub steps: Vec<StepRecord>,
    /// The view after the last step.
    pub final_frame: Frame,
}

impl Episode {
    /// Particle positions at the end (m).
    pub fn final_positions(&self) -> &[Vector3<f32>] {
        self.steps.last().map(|s| s.positions_after.as_slice()).unwrap_or(&[])
    }
}

/// Watches an episode as it runs: an archive, a live stream.
pub trait EpisodeObserver {
    /// Before the first step: the start state and its view.
    fn start(&mut self, _sim: &Sim, _frame: &Frame) -> Result<(), String> {
        Ok(())
    }
    /// After each step: what happened, the state and the new view.
    fn step(&mut self, _step: usize, _record: &StepRecord, _sim: &Sim, _frame: &Frame) -> Result<(), String> {
        Ok(())
    }
    /// Asked before each step: stop here (the completed steps stand)?
    fn stop(&mut self) -> bool {
        false
    }
    /// After the episode ends, however it ends (once `start` has run):
    /// close what was opened.
    fn end(&mut self) -> Result<(), String> {
        Ok(())
    }
}

/// Watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl EpisodeObserver for NoObserver {}

/// Runs `policy` on `config` for the task's step count.
pub fn run_episode(
    task: Task,
    config: &EpisodeConfig,
    policy: &mut dyn Policy,
    demonstration: &Demonstration,
    setup: &Setup,
) -> Result<Episode, LabError> {
    run_episode_observed(task, config, policy, demonstration, setup, &mut NoObserver)
}

/// `run_episode`, telling `observer` about every step as it happens. An
/// observer's error ends the episode with `LabError::Observer`; its `stop`
/// with `LabError::Interrupted`. `observer.end` runs however the episode ends.
pub fn run_episode_observed(
    task: Task,
    config: &EpisodeConfig,
    policy: &mut dyn Policy,
    demonstration: &Demonstration,
    setup: &Setup,
    observer: &mut dyn EpisodeObserver,
) -> Result<Episode, LabError> {
    let mut started = false;
    let result = run_steps(task, config, policy, demonstration, setup, observer, &mut started);
    if started {
        let ended = observer.end().map_err(LabError::Observer);
        if result.is_ok() {
            ended?;
        }
    }
    result
}

fn run_steps(
    task: Task,
    config: &EpisodeConfig,
    policy: &mut dyn Policy,
    demonstration: &Demonstration,
    setup: &Setup,
    observer: &mut dyn EpisodeObserver,
    started: &mut bool,
) -> Result<Episode, LabError> {
    if demonstration.task != task {
        return Err(LabError::Demonstration(format!("it shows {}, not {task}", demonstration.task)));
    }
    if demonstration.width_px != setup.camera.width_px {
        return Err(LabError::Demonstration(format!(
            "its frames are {0} x {0} but the camera is {1} x {1}",
            demonstration.width_px, setup.camera.width_px
        )));
    }
    let mut sim = Sim::new(setup.sim.clone(), &config.cloth)?;
    let mut renderer = Renderer::new(setup.camera);
    let mut frame = renderer.render(sim.cloth());
    *started = true;
    observer.start(&sim, &frame).map_err(LabError::Observer)?;
    policy.begin_episode(task, config.seed);
    let mut steps = Vec::with_capacity(task.steps());
    for step in 0..task.steps() {
        if observer.stop() {
            return Err(LabError::Interrupted { steps: step });
        }
        let decision = {
            let ctx = StepContext {
                step,
                observation: Observation { depth_m: &frame.depth_m, mask: &frame.mask, width_px: frame.width_px },
                demonstration,
                camera: &setup.camera,
                privileged: &sim,
            };
            policy.act(&ctx)?
        };
        let action = match decision.world {
            Some(world) => world,
            None => PickPlace::from_pixels(
                &setup.camera,
                &frame.depth_m,
                Vector2::new(decision.pick_px[0], decision.pick_px[1]),
                Vector2::new(decision.place_px[0], decision.place_px[1]),
            )
            .map_err(|e| LabError::Policy { policy: policy.name(), step, why: e.to_string() })?,
        };
        let report = pick_and_place(&mut sim, &action, &setup.pick)?;
        let observation_depth_m = std::mem::take(&mut frame.depth_m);
        renderer.render_into(sim.cloth(), &mut frame);
        let metrics = StepMetrics::measure(&sim, &frame, report.settled);
        steps.push(StepRecord {
            observation_depth_m,
            metrics,
            pick_px: decision.pick_px,
            place_px: decision.place_px,
            action,
            grasped: report.grasped,
            frames: report.frames,
            positions_after: sim.cloth().positions.clone(),
            diagnostics: decision.diagnostics,
        });
        if let Some(last) = steps.last() {
            observer.step(step, last, &sim, &frame).map_err(LabError::Observer)?;
        }
    }
    Ok(Episode { task, config: config.clone(), policy: policy.name(), steps, final_frame: frame })
}

/// The final state the task's demonstrator reaches on `cloth`: particle
/// positions and the view.
pub fn expert_final(task: Task, cloth: &ClothSpec, setup: &Setup) -> Result<(Vec<Vector3<f32>>, Frame), LabError> {
    let mut sim = Sim::new(setup.sim.clone(), cloth)?;
    let mut expert = Demonstrator::new(task);
    for step in 0..task.steps() {
        let action = expert.action(step, &sim)?;
        pick_and_place(&mut sim, &action, &setup.pick)?;
    }
    let frame = Renderer::new(setup.camera).render(sim.cloth());
    Ok((sim.cloth().positions.clone(), frame))
}
