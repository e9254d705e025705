//! The folding tasks of SPEC section 5, our two garment tasks, and their
//! scripted demonstrators, which read the true particle state.
//!
//! | task | cloth | steps | sub-goal frames |
//! |---|---|---|---|
//! | `double-triangle` | square | corner 2 onto 1; corner 3 onto 0 | 0,1,1,2,2 |
//! | `double-straight` | rectangle | corner 0 onto 1; 2 onto 3; edge-mid 4 onto 7 | 0,1,2,3,3 |
//! | `all-corners-inward` | square | corners 0..3 each 90 % of the way to the centre (all read at the start) | 0,1,2,3,4 |
//! | `corners-edges-inward` | square | 0, 2 toward the centre; 1 toward edge-mid 4; 3 toward edge-mid 7; 90 % each (centre read once) | 0,1,2,3,4 |
//! | `tshirt-fold` | T-shirt | each sleeve end onto the middle of its side of the body; each hem corner onto its shoulder | 0,1,2,3,4 |
//! | `shorts-fold` | shorts | left leg's outer hem corner onto the right one's; the waist's left end onto its right end; that hem corner onto the waist's left end (now on top, at the right) | 0,1,2,3,3 |
//!
//! Positions are read again before each action unless the table says
//! otherwise. Frame 0 of a demonstration is the flat start; frame k the
//! state after action k.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::cloth::{ClothShape, ClothSpec};
use crate::error::SimError;
use crate::garment::Garment;
use crate::keypoints::{self, garment_keypoints};
use crate::picker::PickPlace;
use crate::pose::{CanonicalPose, Labelling};
use crate::sim::Sim;

/// A folding task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// Two diagonal folds of a square.
    DoubleTriangle,
    /// Two folds in half of a rectangle.
    DoubleStraight,
    /// Every corner of a square toward its centre.
    AllCornersInward,
    /// Two corners toward the centre, two toward edge midpoints.
    CornersEdgesInward,
    /// Sleeves in, then hem to shoulders.
    TshirtFold,
    /// One side onto the other, then hem to waist.
    ShortsFold,
}

/// The kind of cloth a task folds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClothKind {
    /// A square grid.
    Square,
    /// A rectangular grid.
    Rect,
    /// A garment.
    Garment(Garment),
}

/// Sub-goal frames the network always takes.
pub const SUBGOAL_FRAMES: usize = 5;

impl Task {
    /// Every task, in the order of the paper's table, then the garments.
    pub const ALL: [Task; 6] = [
        Task::DoubleTriangle,
        Task::DoubleStraight,
        Task::AllCornersInward,
        Task::CornersEdgesInward,
        Task::TshirtFold,
        Task::ShortsFold,
    ];

    /// The name used on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Task::DoubleTriangle => "double-triangle",
            Task::DoubleStraight => "double-straight",
            Task::AllCornersInward => "all-corners-inward",
            Task::CornersEdgesInward => "corners-edges-inward",
            Task::TshirtFold => "tshirt-fold",
            Task::ShortsFold => "shorts-fold",
        }
    }

    /// What it folds.
    pub fn cloth_kind(&self) -> ClothKind {
        match self {
            Task::DoubleTriangle | Task::AllCornersInward | Task::CornersEdgesInward => ClothKind::Square,
            Task::DoubleStraight => ClothKind::Rect,
            Task::TshirtFold => ClothKind::Garment(Garment::TShirt),
            Task::ShortsFold => ClothKind::Garment(Garment::Shorts),
        }
    }

    /// Pick-and-places in one episode.
    pub fn steps(&self) -> usize {
        match self {
            Task::DoubleTriangle => 2,
            Task::DoubleStraight | Task::ShortsFold => 3,
            Task::AllCornersInward | Task::CornersEdgesInward | Task::TshirtFold => 4,
        }
    }

    /// Which demonstration frames fill the 5 sub-goal slots (SPEC section 5).
    pub fn subgoal_frames(&self) -> [usize; SUBGOAL_FRAMES] {
        match self.steps() {
            2 => [0, 1, 1, 2, 2],
            3 => [0, 1, 2, 3, 3],
            _ => [0, 1, 2, 3, 4],
        }
    }

    /// The cloth of the general demonstration (SPEC section 10): a 34.375 cm
    /// square (55 particles a side), a 34.375 x 27.5 cm rectangle (55 x 44),
    /// garments at their default; all at 0 deg.
    pub fn demo_cloth(&self) -> ClothSpec {
        match self.cloth_kind() {
            ClothKind::Square => ClothSpec::square(55),
            ClothKind::Rect => ClothSpec::rect(55, 44),
            ClothKind::Garment(garment) => ClothSpec::new(ClothShape::Garment { garment }),
        }
    }

    /// Whether `shape` is a cloth this task folds.
    pub fn accepts(&self, shape: &ClothShape) -> bool {
        match (self.cloth_kind(), shape) {
            (ClothKind::Square, ClothShape::Square { .. }) => true,
            (ClothKind::Rect, ClothShape::Rect { .. }) => true,
            (ClothKind::Garment(g), ClothShape::Garment { garment }) => g == *garment,
            _ => false,
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Task {
    type Err = SimError;

    fn from_str(s: &str) -> Result<Self, SimError> {
        Task::ALL.into_iter().find(|t| t.name() == s.trim()).ok_or_else(|| SimError::Parse {
            what: "a task",
            input: s.to_string(),
            why: format!("unknown task; use one of {}", Task::ALL.map(|t| t.name()).join(", ")),
        })
    }
}

/// The scripted demonstrator of a task: privileged, it reads particle
/// positions. Create one per episode; it remembers what the task reads once.
///
/// It is pose-canonical unless made `with_labelling(.., Particles)`: the
/// corners it names are those of the cloth relabelled into its canonical
/// window (`crate::pose`), read from the cloth's initial rotation, so that
/// poses giving the camera the same picture get the same actions.
#[derive(Debug, Clone)]
pub struct Demonstrator {
    task: Task,
    labelling: Labelling,
    /// Positions read once at the start (the corners and the centre).
    start: Option<[Vector3<f32>; keypoints::GRID_KEYPOINTS]>,
}

impl Demonstrator {
    /// The task's pose-canonical demonstrator.
    pub fn new(task: Task) -> Self {
        Self::with_labelling(task, Labelling::PoseCanonical)
    }

    /// The task's demonstrator acting on `labelling`'s corners.
    pub fn with_labelling(task: Task, labelling: Labelling) -> Self {
        Self { task, labelling, start: None }
    }

    /// The task.
    pub fn task(&self) -> Task {
        self.task
    }

    /// Whose labels it acts on.
    pub fn labelling(&self) -> Labelling {
        self.labelling
    }

    /// The action of step `step` (0-based) on the cloth as it is now.
    pub fn action(&mut self, step: usize, sim: &Sim) -> Result<PickPlace, SimError> {
        let cloth = sim.cloth();
        if !self.task.accepts(&cloth.spec().shape) {
            return Err(SimError::Parse {
                what: "a cloth for this task",
                input: cloth.spec().shape.to_string(),
                why: format!("{} folds a {:?} cloth", self.task, self.task.cloth_kind()),
            });
        }
        if step >= self.task.steps() {
            return Err(SimError::InvalidConfig {
                field: "step",
                value: step as f64,
                why: "past the task's last step",
            });
        }
        if let Task::TshirtFold | Task::ShortsFold = self.task {
            return Ok(self.garment_action(step, sim));
        }
        let dims = cloth.grid().ok_or(SimError::GridTooSmall { nx: 0, ny: 0 })?;
        let pose = match self.labelling {
            Labelling::PoseCanonical => CanonicalPose::of(&cloth.spec().shape, cloth.spec().rotate_deg),
            Labelling::Particles => {
                CanonicalPose { period_deg: 360.0, turns: 0, canonical_deg: cloth.spec().rotate_deg }
            }
        };
        let now = keypoints::grid_keypoints_at(
            cloth,
            &keypoints::grid_keypoint_particles_by(dims, |x, y| pose.particle(dims, x, y)),
        );
        let start = *self.start.get_or_insert(now);
        let kp = |set: &[Vector3<f32>; 9], k: usize| set[k].xy();
        let toward = |from: Vector2<f32>, to: Vector2<f32>| from + (to - from) * 0.9;
        let (pick, place) = match self.task {
            Task::DoubleTriangle if step == 0 => (kp(&now, 2), kp(&now, 1)),
            Task::DoubleTriangle => (kp(&now, 3), kp(&now, 0)),
            Task::DoubleStraight if step < 2 => (kp(&now, 2 * step), kp(&now, 2 * step + 1)),
            Task::DoubleStraight => (kp(&now, 4), kp(&now, 7)),
            Task::AllCornersInward => (kp(&start, step), toward(kp(&start, step), kp(&start, 8))),
            _ => {
                // Corners Edges Inward: 0 and 2 toward the centre read at the
                // start, then 1 toward edge-mid 4 and 3 toward edge-mid 7.
                let (corner, goal) = [(0, None), (2, None), (1, Some(4)), (3, Some(7))][step];
                let goal = goal.map_or(kp(&start, 8), |e| kp(&now, e));
                (kp(&now, corner), toward(kp(&now, corner), goal))
            }
        };
        Ok(PickPlace::new(pick, place))
    }

    fn garment_action(&mut self, step: usize, sim: &Sim) -> PickPlace {
        let cloth = sim.cloth();
        let named = garment_keypoints(cloth);
        let at = |name: &str| -> Vector2<f32> {
            named.iter().find(|k| k.name == name).map(|k| cloth.positions[k.particle].xy()).unwrap_or_default()
        };
        let mid = |a: &str, b: &str| (at(a) + at(b)) / 2.0;
        let (pick, place) = match (self.task, step) {
            (Task::TshirtFold, 0) => (at("left_sleeve_end"), mid("left_shoulder", "left_hem")),
            (Task::TshirtFold, 1) => (at("right_sleeve_end"), mid("right_shoulder", "right_hem")),
            (Task::TshirtFold, 2) => (at("left_hem"), at("left_shoulder")),
            (Task::TshirtFold, _) => (at("right_hem"), at("right_shoulder")),
            (_, 0) => (at("left_leg_outer"), at("right_leg_outer")),
            (_, 1) => (at("waist_left"), at("waist_right")),
            (_, _) => (at("left_leg_outer"), at("waist_left")),
        };
        PickPlace::new(pick, place)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_padding_has_five_frames() {
        for t in Task::ALL {
            assert_eq!(t.name().parse::<Task>().unwrap(), t);
            let frames = t.subgoal_frames();
            assert_eq!(frames[0], 0);
            assert_eq!(frames[4], t.steps());
        }
        assert!("fold-it".parse::<Task>().unwrap_err().to_string().contains("double-triangle"));
    }
}
