//! `Demonstration`: a general demonstration, the sub-goal depth frames a
//! task's demonstrator produced on the demonstration cloth, with its actions.

use foldsformer_sim::task::SUBGOAL_FRAMES;
use foldsformer_sim::{Camera, ClothSpec, Demonstrator, PickPlaceConfig, SimConfig, Task};
use serde::{Deserialize, Serialize};

use crate::episode::{EpisodeObserver, NoObserver};
use crate::error::LabError;
use crate::scene::Scene;

/// One action of a demonstration, in pixels and on the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DemoAction {
    /// Pick pixel (column, row) in the frame before the action.
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// Pick point on the table (m).
    pub pick_m: [f32; 2],
    /// Place point on the table (m).
    pub place_m: [f32; 2],
}

/// A general demonstration of a task.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// The task shown.
    pub task: Task,
    /// The cloth it was recorded on.
    pub cloth: ClothSpec,
    /// Frame width and height (px).
    pub width_px: u32,
    /// Depth frames (m): the flat start, then the state after each action.
    pub frames_m: Vec<Vec<f32>>,
    /// The actions between the frames.
    pub actions: Vec<DemoAction>,
}

impl Demonstration {
    /// Records the task's demonstrator on `cloth` (by default the task's
    /// demonstration cloth, SPEC section 10).
    pub fn record(
        task: Task,
        cloth: &ClothSpec,
        sim_config: &SimConfig,
        pick_config: &PickPlaceConfig,
        camera: Camera,
    ) -> Result<Self, LabError> {
        Self::record_observed(task, cloth, sim_config, pick_config, camera, &mut NoObserver)
    }

    /// `record`, telling `observer` about every step (to archive it).
    pub fn record_observed(
        task: Task,
        cloth: &ClothSpec,
        sim_config: &SimConfig,
        pick_config: &PickPlaceConfig,
        camera: Camera,
        observer: &mut dyn EpisodeObserver,
    ) -> Result<Self, LabError> {
        if !task.accepts(&cloth.shape) {
            return Err(LabError::Demonstration(format!(
                "{task} folds {:?} cloths, not {}",
                task.cloth_kind(),
                cloth.shape
            )));
        }
        let mut scene = Scene::new(sim_config, cloth, camera)?;
        let mut expert = Demonstrator::new(task);
        let mut frames_m = vec![scene.frame().depth_m.clone()];
        let mut actions = Vec::new();
        scene.start_observed(observer)?;
        let result = (|| -> Result<(), LabError> {
            for step in 0..task.steps() {
                let act = scene.act_on_table(expert.action(step, scene.sim())?);
                actions.push(DemoAction {
                    pick_px: act.pick_px,
                    place_px: act.place_px,
                    pick_m: act.action.pick_m,
                    place_m: act.action.place_m,
                });
                scene.step_observed(step, act, pick_config, observer)?;
                frames_m.push(scene.frame().depth_m.clone());
            }
            Ok(())
        })();
        let ended = observer.end().map_err(LabError::Observer);
        result?;
        ended?;
        Ok(Self { task, cloth: cloth.clone(), width_px: camera.width_px, frames_m, actions })
    }

    /// Checks that the frames and actions fit the task and each other.
    pub fn validate(&self) -> Result<(), LabError> {
        let bad = |why: String| Err(LabError::Demonstration(why));
        let steps = self.task.steps();
        if self.frames_m.len() != steps + 1 {
            return bad(format!(
                "{} has {steps} steps, so {} frames, but {} were given",
                self.task,
                steps + 1,
                self.frames_m.len()
            ));
        }
        if self.actions.len() != steps {
            return bad(format!("{} has {steps} steps but {} actions were given", self.task, self.actions.len()));
        }
        let pixels = (self.width_px * self.width_px) as usize;
        if let Some((k, f)) = self.frames_m.iter().enumerate().find(|(_, f)| f.len() != pixels) {
            return bad(format!("frame {k} has {} pixels, expected {pixels} ({w} x {w})", f.len(), w = self.width_px));
        }
        if self.frames_m.iter().flatten().any(|d| !d.is_finite() || *d <= 0.0) {
            return bad("a depth value is not a positive finite number".to_string());
        }
        Ok(())
    }

    /// The five sub-goal frames, padded as the task says (SPEC section 5).
    pub fn subgoals(&self) -> Result<[&[f32]; SUBGOAL_FRAMES], LabError> {
        self.validate()?;
        Ok(self.task.subgoal_frames().map(|k| self.frames_m[k].as_slice()))
    }
}
