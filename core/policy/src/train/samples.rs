//! Training samples cut from trajectories (SPEC section 6), and the split
//! into training and validation by trajectory.
//!
//! A trajectory holds observations o_0 .. o_M, preprocessed to the
//! network's resolution, and the M actions between them as pixel labels.
//! - Random trajectories (`Subgoals::Windows`): every window of 5
//!   consecutive observations o_i .. o_{i+4} is a demonstration; each of its
//!   first 4 observations o_{i+j} with the action taken from it is a sample.
//!   A trajectory of 8 actions gives 5 windows x 4 = 20 samples.
//! - Expert trajectories (`Subgoals::Pattern`): the task's padded sub-goal
//!   frames (Double Triangle [0,1,1,2,2], ...) are the demonstration; each
//!   observation o_j before an action is a sample labelled with that action.
//! - On-policy trajectories (`Subgoals::Borrowed`, DAgger's relabelling):
//!   a policy's observations, each labelled with the expert's action from
//!   it. Their own frames are no demonstration, so every sample borrows the
//!   sub-goal frames of an expert trajectory of the same task (drawn per
//!   sample, seeded, whatever `expert_demo` says).

use rand::seq::{IndexedRandom, SliceRandom};
use rand_chacha::ChaCha8Rng;

use crate::error::PolicyError;
use crate::train::config::ExpertDemo;
use crate::train::rng::stream;

/// Sub-goal frames per demonstration.
pub const SUBGOALS: usize = 5;

/// How a trajectory's demonstrations are cut.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Subgoals {
    /// Every window of 5 consecutive observations (random data).
    Windows,
    /// One demonstration: these observation indices, padded (expert data).
    /// Trajectories with the same `group` (the task) may lend each other
    /// their frames (`expert_demo = "other"`).
    Pattern {
        /// The 5 frame indices.
        frames: [usize; SUBGOALS],
        /// The task, for example `double-triangle`.
        group: String,
    },
    /// An on-policy trajectory: its samples borrow the sub-goal frames
    /// `frames` of a `Pattern` trajectory of the same `group`; with none
    /// among the same split it gives no samples.
    Borrowed {
        /// The 5 frame indices, in the borrowed trajectory.
        frames: [usize; SUBGOALS],
        /// The task.
        group: String,
    },
}

/// One action as pixel labels at the network's resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Label {
    /// Pick pixel (column, row).
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
}

/// One trajectory, ready for training.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainTrajectory {
    /// Where it came from (a file name), for error messages.
    pub name: String,
    /// Observations, preprocessed (`Preprocess::frame`), `img_px` square.
    pub frames: Vec<Vec<f32>>,
    /// The actions: `labels[k]` was taken from `frames[k]`.
    pub labels: Vec<Label>,
    /// How its demonstrations are cut.
    pub subgoals: Subgoals,
}

/// Trajectories at one resolution.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainingSet {
    /// Image width and height of every frame (px).
    pub img_px: usize,
    /// The trajectories.
    pub trajectories: Vec<TrainTrajectory>,
}

/// A frame: (trajectory, observation index).
pub type FrameRef = (u32, u16);

/// One sample: an observation, its demonstration, its label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    /// The trajectory of the observation and label.
    pub traj: u32,
    /// The observation's index.
    pub obs: u16,
    /// The label's action index (= `obs`).
    pub action: u16,
    /// The trajectory the sub-goal frames come from.
    pub goal_traj: u32,
    /// The 5 sub-goal frames' indices in `goal_traj`.
    pub goals: [u16; SUBGOALS],
    /// The next sub-goal (the goal-conditioned model's one goal).
    pub next_goal: u16,
}

impl TrainingSet {
    /// Checks shapes and labels; a trajectory that cannot give samples is an error naming it.
    pub fn validate(&self) -> Result<(), PolicyError> {
        let n = self.img_px;
        if self.trajectories.is_empty() {
            return Err(PolicyError::Input("no trajectories to train on".into()));
        }
        for t in &self.trajectories {
            let bad = |why: String| Err(PolicyError::Input(format!("trajectory {}: {why}", t.name)));
            if t.frames.len() != t.labels.len() + 1 {
                return bad(format!("{} observations for {} actions", t.frames.len(), t.labels.len()));
            }
            if let Some(f) = t.frames.iter().find(|f| f.len() != n * n) {
                return bad(format!("a frame of {} values, expected {n} x {n}", f.len()));
            }
            if let Some(l) = t.labels.iter().find(|l| l.pick_px.iter().chain(&l.place_px).any(|c| !c.is_finite())) {
                return bad(format!("a label that is not a number: {l:?}"));
            }
            match &t.subgoals {
                Subgoals::Windows if t.frames.len() < SUBGOALS => {
                    return bad(format!("{} observations; windows need at least {SUBGOALS}", t.frames.len()));
                }
                Subgoals::Pattern { frames, .. } | Subgoals::Borrowed { frames, .. }
                    if frames.iter().any(|&k| k >= t.frames.len()) =>
                {
                    return bad(format!("sub-goal frames {frames:?} past its {} observations", t.frames.len()));
                }
                _ => {}
            }
        }
        Ok(())
    }
}

/// Steps of a padded pattern: the distinct frames after the first.
fn pattern_steps(frames: &[usize; SUBGOALS]) -> usize {
    frames.iter().copied().max().unwrap_or(0)
}

impl Label {
    /// Whether both pixels lie in an `n` px image (random actions can
    /// place the cloth partly out of view; such labels cannot be targets).
    pub fn inside(&self, n: usize) -> bool {
        let ok = |c: f32| (-0.5..=n as f32 - 0.5).contains(&c);
        self.pick_px.iter().chain(&self.place_px).all(|c| ok(*c))
    }
}

/// Every sample of the trajectories `ids` whose label lies in the image
/// (the others are left out: `count_outside` counts them). For `ExpertDemo::Other` the
/// sub-goal trajectory is drawn, per sample, among the other trajectories
/// of `ids` in the same group with at least as many observations (seeded).
pub fn cut_samples(set: &TrainingSet, ids: &[u32], demo: ExpertDemo, seed: u64) -> Vec<Sample> {
    let mut out = all_samples(set, ids, demo, seed);
    out.retain(|s| set.trajectories[s.traj as usize].labels[s.action as usize].inside(set.img_px));
    out
}

/// Samples of `ids` left out because their label lies outside the image.
pub fn count_outside(set: &TrainingSet, ids: &[u32], demo: ExpertDemo, seed: u64) -> usize {
    let all = all_samples(set, ids, demo, seed);
    all.iter().filter(|s| !set.trajectories[s.traj as usize].labels[s.action as usize].inside(set.img_px)).count()
}

fn all_samples(set: &TrainingSet, ids: &[u32], demo: ExpertDemo, seed: u64) -> Vec<Sample> {
    let mut out = Vec::new();
    for &id in ids {
        let t = &set.trajectories[id as usize];
        match &t.subgoals {
            Subgoals::Windows => {
                for i in 0..=(t.frames.len() - SUBGOALS) {
                    for j in 0..SUBGOALS - 1 {
                        let goals = std::array::from_fn(|k| (i + k) as u16);
                        let obs = (i + j) as u16;
                        out.push(Sample { traj: id, obs, action: obs, goal_traj: id, goals, next_goal: obs + 1 });
                    }
                }
            }
            Subgoals::Pattern { frames, group } | Subgoals::Borrowed { frames, group } => {
                let borrowed = matches!(t.subgoals, Subgoals::Borrowed { .. });
                // The expert trajectories that may lend this one their frames.
                let lenders = || -> Vec<u32> {
                    ids.iter()
                        .copied()
                        .filter(|&o| o != id)
                        .filter(|&o| {
                            let other = &set.trajectories[o as usize];
                            matches!(&other.subgoals, Subgoals::Pattern { frames: f, group: g } if g == group && f == frames)
                        })
                        .collect()
                };
                let partners: Vec<u32> = match (borrowed, demo) {
                    (true, _) => lenders(),
                    (false, ExpertDemo::Same) => vec![id],
                    (false, ExpertDemo::Other) => {
                        let p = lenders();
                        if p.is_empty() { vec![id] } else { p }
                    }
                };
                if partners.is_empty() {
                    continue;
                }
                let mut rng: ChaCha8Rng = stream(seed, &[0x5045_4552, u64::from(id)]);
                let steps = pattern_steps(frames).min(t.labels.len());
                for j in 0..steps {
                    let goal_traj = *partners.choose(&mut rng).unwrap_or(&id);
                    out.push(Sample {
                        traj: id,
                        obs: j as u16,
                        action: j as u16,
                        goal_traj,
                        goals: frames.map(|k| k as u16),
                        next_goal: (j + 1) as u16,
                    });
                }
            }
        }
    }
    out
}

/// Splits trajectory indices into (training, validation): a seeded shuffle,
/// then the first `round(val_fraction x n)` (at least 1 when the fraction is
/// positive and there are 2 or more) go to validation. Both lists sorted.
pub fn split_by_trajectory(n: usize, val_fraction: f64, seed: u64) -> (Vec<u32>, Vec<u32>) {
    let mut ids: Vec<u32> = (0..n as u32).collect();
    let mut rng: ChaCha8Rng = stream(seed, &[0x0053_504c_4954]);
    ids.shuffle(&mut rng);
    let mut n_val = (val_fraction * n as f64).round() as usize;
    if val_fraction > 0.0 && n >= 2 {
        n_val = n_val.clamp(1, n - 1);
    }
    let mut val = ids[..n_val].to_vec();
    let mut train = ids[n_val..].to_vec();
    val.sort_unstable();
    train.sort_unstable();
    (train, val)
}
