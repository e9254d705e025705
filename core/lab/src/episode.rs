//! Episodes: a policy folding one cloth closed loop for the task's step
//! count, with everything that happened recorded.

use foldsformer_sim::{
    Camera, ClothSpec, Demonstrator, Frame, PickPlace, PickPlaceConfig, PickerFrame, Renderer, Sim, SimConfig, Task,
    pick_and_place,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::demonstration::Demonstration;
use crate::error::{LabError, ObserverError};
use crate::policy::{Diagnostics, Policy};
use crate::scene::Scene;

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

/// How far inside the image's edge every particle of a flat cloth must
/// project for the cloth to lie wholly in view (px): a pick needs the
/// pixels around it.
pub const VIEW_MARGIN_PX: f32 = 2.0;

impl Setup {
    /// Whether the cloth of `spec`, laid flat, lies wholly in the camera's
    /// view (every particle `VIEW_MARGIN_PX` inside the image's edge).
    pub fn sees_whole(&self, spec: &ClothSpec) -> Result<bool, LabError> {
        sees_whole(&self.sim, self.camera, spec)
    }
}

/// `Setup::sees_whole` for a simulator's cloth and a camera.
pub fn sees_whole(sim: &SimConfig, camera: Camera, spec: &ClothSpec) -> Result<bool, LabError> {
    let cloth = foldsformer_sim::Cloth::new(spec, sim.rest_height_m, sim.total_mass_kg)?;
    Ok(camera.sees_all(&cloth.positions, VIEW_MARGIN_PX))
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
    fn start(&mut self, _sim: &Sim, _frame: &Frame) -> Result<(), ObserverError> {
        Ok(())
    }
    /// After each step: what happened, the state and the new view.
    fn step(&mut self, _step: usize, _record: &StepRecord, _sim: &Sim, _frame: &Frame) -> Result<(), ObserverError> {
        Ok(())
    }
    /// During each step's pick-and-place, after every simulated frame: the
    /// cloth in motion and where the picker is (for watching the fold).
    fn motion(&mut self, _step: usize, _sim: &Sim, _picker: &PickerFrame) -> Result<(), ObserverError> {
        Ok(())
    }
    /// Before `start`, when known (evaluation, `run`): the scripted expert's
    /// particle positions after each step on the same cloth.
    fn expert(&mut self, _states: &[Vec<Vector3<f32>>]) {}
    /// Asked before each step: stop here (the completed steps stand)?
    fn stop(&mut self) -> bool {
        false
    }
    /// After the episode ends, however it ends (once `start` has run):
    /// close what was opened.
    fn end(&mut self) -> Result<(), ObserverError> {
        Ok(())
    }
}

impl<T: EpisodeObserver + ?Sized> EpisodeObserver for &mut T {
    fn start(&mut self, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        (**self).start(sim, frame)
    }
    fn step(&mut self, step: usize, record: &StepRecord, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        (**self).step(step, record, sim, frame)
    }
    fn motion(&mut self, step: usize, sim: &Sim, picker: &PickerFrame) -> Result<(), ObserverError> {
        (**self).motion(step, sim, picker)
    }
    fn expert(&mut self, states: &[Vec<Vector3<f32>>]) {
        (**self).expert(states)
    }
    fn stop(&mut self) -> bool {
        (**self).stop()
    }
    fn end(&mut self) -> Result<(), ObserverError> {
        (**self).end()
    }
}

/// Watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl EpisodeObserver for NoObserver {}

/// Several observers watching one episode (an archive and a Rerun stream),
/// each told everything in order. `stop` is asked of all of them.
#[derive(Default)]
pub struct Observers<'a>(pub Vec<Box<dyn EpisodeObserver + 'a>>);

impl std::fmt::Debug for Observers<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Observers({})", self.0.len())
    }
}

impl EpisodeObserver for Observers<'_> {
    fn start(&mut self, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        self.0.iter_mut().try_for_each(|o| o.start(sim, frame))
    }
    fn step(&mut self, step: usize, record: &StepRecord, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        self.0.iter_mut().try_for_each(|o| o.step(step, record, sim, frame))
    }
    fn motion(&mut self, step: usize, sim: &Sim, picker: &PickerFrame) -> Result<(), ObserverError> {
        self.0.iter_mut().try_for_each(|o| o.motion(step, sim, picker))
    }
    fn expert(&mut self, states: &[Vec<Vector3<f32>>]) {
        self.0.iter_mut().for_each(|o| o.expert(states));
    }
    fn stop(&mut self) -> bool {
        // Not `any`: every observer is asked, none short-circuited.
        #[allow(clippy::unnecessary_fold)]
        self.0.iter_mut().fold(false, |any, o| o.stop() || any)
    }
    fn end(&mut self) -> Result<(), ObserverError> {
        // Every observer closes, even after one fails; the first error stands.
        let mut first = Ok(());
        for o in &mut self.0 {
            let r = o.end();
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}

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
    let mut scene = Scene::new(&setup.sim, &config.cloth, setup.camera)?;
    *started = true;
    scene.start_observed(observer)?;
    policy.begin_episode(task, config.seed);
    let mut steps = Vec::with_capacity(task.steps());
    for step in 0..task.steps() {
        if observer.stop() {
            return Err(LabError::Interrupted { steps: step });
        }
        let decision = scene.decide(policy, step, demonstration)?;
        let act =
            scene.act_of(decision).map_err(|e| LabError::Policy { policy: policy.name(), step, why: e.to_string() })?;
        steps.push(scene.step_observed(step, act, &setup.pick, observer)?);
    }
    Ok(Episode { task, config: config.clone(), policy: policy.name(), steps, final_frame: scene.into_frame() })
}

/// The final state the task's demonstrator reaches on `cloth`: particle
/// positions and the view.
pub fn expert_final(task: Task, cloth: &ClothSpec, setup: &Setup) -> Result<(Vec<Vector3<f32>>, Frame), LabError> {
    let (mut states, frame) = expert_states(task, cloth, setup)?;
    Ok((states.pop().unwrap_or_default(), frame))
}

/// Particle positions after each step of a run.
pub type ExpertStates = Vec<Vec<Vector3<f32>>>;

/// The task's demonstrator on `cloth`: the particle positions after each
/// step, and the final view.
pub fn expert_states(task: Task, cloth: &ClothSpec, setup: &Setup) -> Result<(ExpertStates, Frame), LabError> {
    let mut sim = Sim::new(setup.sim.clone(), cloth)?;
    let mut expert = Demonstrator::new(task);
    let mut states = Vec::with_capacity(task.steps());
    for step in 0..task.steps() {
        let action = expert.action(step, &sim)?;
        pick_and_place(&mut sim, &action, &setup.pick)?;
        states.push(sim.cloth().positions.clone());
    }
    let frame = Renderer::new(setup.camera).render(sim.cloth());
    Ok((states, frame))
}
