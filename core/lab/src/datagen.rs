//! Training trajectories: random corner-biased pick-and-places for
//! pre-training and the experts' folds for fine-tuning (SPEC section 6).
//!
//! Every trajectory is drawn from its own RNG (ChaCha8, a specified
//! stream), seeded by the run's seed and the trajectory's index, so a
//! trajectory is the same whichever machine, shard or thread makes it.
//!
//! Random trajectories (`random_trajectory`):
//! * cloth: a side of `min_side..=max_side` particles (default 50..=59),
//!   square or rectangle with equal odds; a rectangle's other side is
//!   `int(side x U(0.7, 0.9))`; flat, centred, rotated by U(-45, 45) deg
//!   (the paper's; `RandomPlan::rotate_deg` sets another window);
//! * each action: with probability `corner_bias` the pick is one of the
//!   cloth's four corner particles, otherwise a particle drawn uniformly;
//!   the place is the pick moved, along each table axis, U(5, 30) cm toward
//!   the cloth's current bounding-box centre (the published code's rule),
//!   kept inside the camera's view.
//!
//! Expert trajectories (`expert_trajectory`): the task's cloth kind with a
//! random size as above (garments at their size) and rotation, folded by
//! the task's demonstrator, pose-canonical unless the plan says otherwise
//! (`RandomPlan::labels`; `foldsformer_sim::pose`): any window of rotations,
//! the full circle included, gives labels consistent with the pictures.

use foldsformer_sim::{
    Camera, ClothKind, ClothShape, ClothSpec, Demonstrator, Labelling, PickPlace, PickPlaceConfig, SimConfig, Task,
    keypoints,
};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng as StdRng;
use serde::{Deserialize, Serialize};

use crate::error::LabError;
use crate::scene::Scene;

/// How random trajectories are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RandomPlan {
    /// Actions per trajectory. Default 8.
    pub horizon: usize,
    /// Probability that a pick is a corner. Default 0.8.
    pub corner_bias: f64,
    /// Smallest side (particles). Default 50.
    pub min_side: usize,
    /// Largest side (particles). Default 59.
    pub max_side: usize,
    /// The initial rotation is drawn from U(min, max) (deg, about the
    /// vertical axis). Default [-45, 45], the paper's. Left out of the
    /// manifest when it is the default, so that datasets made before it
    /// existed still resume. Kept in f64 so that a window such as 50.3
    /// reads back from the manifest as written; the draw is in f32, as it
    /// always was.
    #[serde(default = "paper_rotate_deg", skip_serializing_if = "is_paper_rotate_deg")]
    pub rotate_deg: [f64; 2],
    /// Whose corners the demonstrator acts on (expert and on-policy data;
    /// random picks do not name corners). Default pose-canonical: the same
    /// picture always gets the same label, whatever the window. A manifest
    /// without the field was labelled by particles, and reads back so.
    #[serde(default = "particle_labels", skip_serializing_if = "is_particle_labels")]
    pub labels: Labelling,
}

fn particle_labels() -> Labelling {
    Labelling::Particles
}

fn is_particle_labels(l: &Labelling) -> bool {
    *l == Labelling::Particles
}

/// The paper's window of initial rotations (deg), SPEC section 6.
pub const PAPER_ROTATE_DEG: [f64; 2] = [-45.0, 45.0];

fn paper_rotate_deg() -> [f64; 2] {
    PAPER_ROTATE_DEG
}

fn is_paper_rotate_deg(r: &[f64; 2]) -> bool {
    *r == PAPER_ROTATE_DEG
}

impl Default for RandomPlan {
    fn default() -> Self {
        Self {
            horizon: 8,
            corner_bias: 0.8,
            min_side: 50,
            max_side: 59,
            rotate_deg: PAPER_ROTATE_DEG,
            labels: Labelling::PoseCanonical,
        }
    }
}

/// One action of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryAction {
    /// Pick pixel in the observation before the action.
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// The action on the table (m).
    pub action: PickPlace,
    /// The grasped particle, `None` for a miss.
    pub grasped: Option<usize>,
}

/// A trajectory: observations o_0 .. o_M and the actions between them.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The task, for expert trajectories.
    pub task: Option<Task>,
    /// The cloth.
    pub cloth: ClothSpec,
    /// Image width and height (px).
    pub width_px: u32,
    /// Depth observations (m), one more than actions.
    pub depth_m: Vec<Vec<f32>>,
    /// Cloth masks with each observation.
    pub masks: Vec<Vec<bool>>,
    /// Shaded colour images (3 bytes a pixel) with each observation.
    pub rgb: Vec<Vec<u8>>,
    /// Particle positions (m) with each observation.
    pub positions: Vec<Vec<Vector3<f32>>>,
    /// The actions: those executed, or for an on-policy trajectory the
    /// demonstrator's labels of its observations (see `on_policy`).
    pub actions: Vec<TrajectoryAction>,
    /// For an on-policy trajectory (`crate::on_policy`): the policy that
    /// acted and what it did. `None`: `actions` are what was executed.
    pub on_policy: Option<OnPolicyRun>,
}

/// Who acted in an on-policy trajectory, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct OnPolicyRun {
    /// The policy's name (a checkpoint's, with its weights digest).
    pub policy: String,
    /// The actions it executed, one per step.
    pub executed: Vec<TrajectoryAction>,
}

/// The RNG of trajectory `index` of a run seeded `seed`.
pub fn trajectory_rng(seed: u64, index: u64) -> StdRng {
    // SplitMix64 of the pair, so that neighbouring indices get unrelated streams.
    let mut z = seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    StdRng::seed_from_u64(z ^ (z >> 31))
}

/// Draws a cloth (`draw_cloth`) until one lies wholly in the camera's view
/// (`episode::sees_whole`). Every cloth of 60 particles a side or fewer
/// does at any rotation, so the paper's sizes draw what they always drew;
/// a larger one at a rotation that puts its corners outside is drawn again.
pub(crate) fn random_cloth(
    rng: &mut StdRng,
    kind: ClothKind,
    plan: &RandomPlan,
    sim: &SimConfig,
    camera: Camera,
) -> Result<ClothSpec, LabError> {
    const TRIES: usize = 100;
    for _ in 0..TRIES {
        let spec = draw_cloth(rng, kind, plan);
        if crate::episode::sees_whole(sim, camera, &spec)? {
            return Ok(spec);
        }
    }
    Err(LabError::Demonstration(format!(
        "{TRIES} cloths of {} to {} particles a side in a row did not fit in the camera's view: lower the largest side",
        plan.min_side, plan.max_side
    )))
}

/// A random cloth of `kind`, flat, centred, rotated by U(plan.rotate_deg) deg: grids
/// get a side of `min_side..=max_side` particles (a rectangle's other side
/// `int(side x U(0.7, 0.9))`), garments their one size.
pub(crate) fn draw_cloth(rng: &mut StdRng, kind: ClothKind, plan: &RandomPlan) -> ClothSpec {
    let side = |rng: &mut StdRng| rng.random_range(plan.min_side..=plan.max_side.max(plan.min_side));
    let shape = match kind {
        ClothKind::Square => ClothShape::Square { n: side(rng) },
        ClothKind::Rect => {
            let nx = side(rng);
            ClothShape::Rect { nx, ny: ((nx as f64 * rng.random_range(0.7..0.9)) as usize).max(2) }
        }
        ClothKind::Garment(garment) => ClothShape::Garment { garment },
    };
    let [lo, hi] = plan.rotate_deg.map(|d| d as f32);
    // An empty window is one fixed rotation (random_range wants lo < hi).
    let rotate = if lo < hi { rng.random_range(lo..hi) } else { lo };
    ClothSpec::new(shape).rotated(rotate)
}

/// A trajectory being made, one `Scene` step at a time.
struct Recorder {
    scene: Scene,
    traj: Trajectory,
}

impl Recorder {
    fn new(task: Option<Task>, cloth: ClothSpec, sim: &SimConfig, camera: Camera) -> Result<Self, LabError> {
        let scene = Scene::new(sim, &cloth, camera)?;
        let frame = scene.frame();
        let traj = Trajectory {
            task,
            cloth,
            width_px: camera.width_px,
            depth_m: vec![frame.depth_m.clone()],
            masks: vec![frame.mask.clone()],
            rgb: vec![frame.rgb.clone()],
            positions: vec![scene.sim().cloth().positions.clone()],
            actions: Vec::new(),
            on_policy: None,
        };
        Ok(Self { scene, traj })
    }

    fn act(&mut self, action: PickPlace, pick: &PickPlaceConfig) -> Result<(), LabError> {
        let act = self.scene.act_on_table(action);
        let record = self.scene.step(act, pick, |_, _| {})?;
        self.traj.actions.push(TrajectoryAction {
            pick_px: record.pick_px,
            place_px: record.place_px,
            action: record.action,
            grasped: record.grasped,
        });
        let frame = self.scene.frame();
        self.traj.depth_m.push(frame.depth_m.clone());
        self.traj.masks.push(frame.mask.clone());
        self.traj.rgb.push(frame.rgb.clone());
        self.traj.positions.push(record.positions_after);
        Ok(())
    }
}

/// Random trajectory `index` of a run seeded `seed`.
pub fn random_trajectory(
    seed: u64,
    index: u64,
    plan: &RandomPlan,
    sim: &SimConfig,
    pick_cfg: &PickPlaceConfig,
    camera: Camera,
) -> Result<Trajectory, LabError> {
    let mut rng = trajectory_rng(seed, index);
    let square = rng.random_bool(0.5);
    let cloth = random_cloth(&mut rng, if square { ClothKind::Square } else { ClothKind::Rect }, plan, sim, camera)?;
    let mut rec = Recorder::new(None, cloth, sim, camera)?;
    let half_view = camera.height_m * camera.center_px() / camera.focal_px() - 0.01;
    for _ in 0..plan.horizon {
        let cloth = rec.scene.sim().cloth();
        let corners = keypoints::grid_keypoints(cloth).ok_or(LabError::Demonstration("a grid cloth".into()))?;
        let pick = if rng.random_bool(plan.corner_bias.clamp(0.0, 1.0)) {
            corners[rng.random_range(0..4)].xy()
        } else {
            cloth.positions[rng.random_range(0..cloth.len())].xy()
        };
        let centre = corners[8].xy();
        let mut place = pick;
        for axis in 0..2 {
            let toward = if centre[axis] >= pick[axis] { 1.0 } else { -1.0 };
            place[axis] = (pick[axis] + toward * rng.random_range(0.05..0.30)).clamp(-half_view, half_view);
        }
        rec.act(PickPlace::new(pick, place), pick_cfg)?;
    }
    Ok(rec.traj)
}

/// Expert trajectory `index` of task `task` in a run seeded `seed`.
pub fn expert_trajectory(
    task: Task,
    seed: u64,
    index: u64,
    plan: &RandomPlan,
    sim: &SimConfig,
    pick: &PickPlaceConfig,
    camera: Camera,
) -> Result<Trajectory, LabError> {
    let mut rng = trajectory_rng(seed, index);
    let cloth = random_cloth(&mut rng, task.cloth_kind(), plan, sim, camera)?;
    let mut rec = Recorder::new(Some(task), cloth, sim, camera)?;
    let mut expert = Demonstrator::with_labelling(task, plan.labels);
    for step in 0..task.steps() {
        let action = expert.action(step, rec.scene.sim())?;
        rec.act(action, pick)?;
    }
    Ok(rec.traj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Setup;
    use foldsformer_sim::{Renderer, Sim};

    fn first_frame(spec: &ClothSpec) -> (Vec<f32>, Vec<bool>, Vec<Vector3<f32>>) {
        let setup = Setup::default();
        let sim = Sim::new(setup.sim.clone(), spec).unwrap();
        let frame = Renderer::new(setup.camera).render(sim.cloth());
        (frame.depth_m, frame.mask, sim.cloth().positions.clone())
    }

    /// Why a window of rotations 90 deg wide (`RandomPlan::rotate_deg`):
    /// a square turned by 60 deg and one turned by -30 deg give the camera
    /// the same picture, while their corner 2 (SPEC section 5) lies 90 deg
    /// apart. A rectangle's pictures differ.
    #[test]
    fn a_square_at_60_deg_looks_like_one_at_minus_30_deg_and_a_rectangle_does_not() {
        let (depth_a, mask_a, pos_a) = first_frame(&ClothSpec::square(50).rotated(60.0));
        let (depth_b, mask_b, pos_b) = first_frame(&ClothSpec::square(50).rotated(-30.0));
        let differ = mask_a.iter().zip(&mask_b).filter(|(a, b)| a != b).count();
        let inside = mask_a.iter().filter(|m| **m).count();
        assert!(inside > 1000 && differ * 100 < inside, "{differ} of {inside} mask pixels differ");
        let worst = depth_a
            .iter()
            .zip(&depth_b)
            .zip(mask_a.iter().zip(&mask_b))
            .filter(|(_, (a, b))| **a && **b)
            .map(|((x, y), _)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-3, "depth differs by {worst} m on the cloth");
        let corner2 = 49; // (nx - 1, 0)
        let apart = (pos_a[corner2].xy() - pos_b[corner2].xy()).norm();
        assert!(apart > 0.2, "corner 2 is {apart} m from itself: the two poses are different cloths to the expert");

        let (_, rect_a, _) = first_frame(&ClothSpec::rect(50, 40).rotated(60.0));
        let (_, rect_b, _) = first_frame(&ClothSpec::rect(50, 40).rotated(-30.0));
        let differ = rect_a.iter().zip(&rect_b).filter(|(a, b)| a != b).count();
        let inside = rect_a.iter().filter(|m| **m).count();
        assert!(differ * 10 > inside, "a rectangle's pictures differ: {differ} of {inside} pixels");
    }

    #[test]
    fn cloths_are_drawn_inside_the_window() {
        let plan = RandomPlan { min_side: 8, max_side: 10, rotate_deg: [50.3, 80.7], ..RandomPlan::default() };
        for index in 0..20 {
            let mut rng = trajectory_rng(4, index);
            let spec = draw_cloth(&mut rng, ClothKind::Square, &plan);
            assert!((50.3..80.7).contains(&spec.rotate_deg), "{}", spec.rotate_deg);
        }
        let fixed = RandomPlan { rotate_deg: [30.0, 30.0], ..plan };
        assert_eq!(draw_cloth(&mut trajectory_rng(4, 0), ClothKind::Rect, &fixed).rotate_deg, 30.0);
    }

    /// The paper's window draws what the code drew before the window was a
    /// setting (the side, then `random_range(-45.0f32..45.0)`), and writes
    /// the plan as it did then: the datasets made before still resume.
    #[test]
    fn the_default_window_draws_and_writes_as_before() {
        let plan = RandomPlan::default();
        for index in 0..50 {
            let mut old = trajectory_rng(9, index);
            let _side: usize = old.random_range(plan.min_side..=plan.max_side);
            let before: f32 = old.random_range(-45.0..45.0);
            let now = draw_cloth(&mut trajectory_rng(9, index), ClothKind::Square, &plan).rotate_deg;
            assert_eq!(before.to_bits(), now.to_bits(), "episode {index}");
        }
        let old = RandomPlan { labels: Labelling::Particles, ..plan };
        assert_eq!(
            serde_json::to_string(&old).unwrap(),
            r#"{"horizon":8,"corner_bias":0.8,"min_side":50,"max_side":59}"#
        );
        // A manifest written before the labels existed was labelled by particles.
        let back: RandomPlan =
            serde_json::from_str(r#"{"horizon":8,"corner_bias":0.8,"min_side":50,"max_side":59}"#).unwrap();
        assert_eq!(back, old);
        assert!(serde_json::to_string(&plan).unwrap().ends_with(r#""labels":"pose-canonical"}"#));
        // A window of tenths reads back from the manifest as written.
        let window = RandomPlan { rotate_deg: [-15.9, 74.6], ..plan };
        let back: RandomPlan = serde_json::from_value(serde_json::to_value(window).unwrap()).unwrap();
        assert_eq!(back, window);
    }
}
