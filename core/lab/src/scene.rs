//! The one stepping loop: a cloth in the simulator under the camera, where
//! a step is one pick-and-place, the view rendered after it, and its
//! record. Episodes, demonstrations, data generation, `sim fold` and the
//! workbench's worker all step through `Scene`.

use foldsformer_sim::{
    Camera, ClothSpec, Frame, PickPlace, PickPlaceConfig, PickerFrame, Renderer, Sim, SimConfig, pick_and_place_with,
};
use nalgebra::Vector2;

use crate::demonstration::Demonstration;
use crate::episode::{EpisodeObserver, StepMetrics, StepRecord};
use crate::error::LabError;
use crate::policy::{Decision, Diagnostics, Observation, Policy, StepContext, pixel_of};

/// One step's action: on the table, and the pixels it was chosen at.
#[derive(Debug, Clone, PartialEq)]
pub struct Act {
    /// The pick-and-place on the table (m).
    pub action: PickPlace,
    /// The pick pixel (column, row) of the view it was chosen on.
    pub pick_px: [f32; 2],
    /// The place pixel.
    pub place_px: [f32; 2],
    /// What the policy that chose it reported (empty for scripted actions).
    pub diagnostics: Diagnostics,
}

/// A cloth in the simulator, seen by the camera.
#[derive(Debug)]
pub struct Scene {
    sim: Sim,
    renderer: Renderer,
    frame: Frame,
}

impl Scene {
    /// `cloth` laid flat in a simulator of `sim`, and its first view.
    pub fn new(sim: &SimConfig, cloth: &ClothSpec, camera: Camera) -> Result<Self, LabError> {
        let sim = Sim::new(sim.clone(), cloth)?;
        let mut renderer = Renderer::new(camera);
        let frame = renderer.render(sim.cloth());
        Ok(Self { sim, renderer, frame })
    }

    /// The simulator (the cloth's state).
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The current view.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// Puts the cloth's particles at `positions`, at rest (an archived
    /// state, say), and renders the view of them.
    pub fn set_positions(&mut self, positions: &[nalgebra::Vector3<f32>]) -> Result<(), LabError> {
        self.sim.set_positions(positions)?;
        self.renderer.render_into(self.sim.cloth(), &mut self.frame);
        Ok(())
    }

    /// Puts the cloth and the solver in an archived step's whole state (its
    /// particles and `SolverState`): from here the scene goes on exactly as
    /// the archived run did. Renders the view.
    pub fn set_state(
        &mut self,
        positions: &[nalgebra::Vector3<f32>],
        solver: &foldsformer_sim::SolverState,
    ) -> Result<(), LabError> {
        self.sim.set_state(positions, solver)?;
        self.renderer.render_into(self.sim.cloth(), &mut self.frame);
        Ok(())
    }

    /// The last view, keeping nothing else.
    pub fn into_frame(self) -> Frame {
        self.frame
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
    }

    /// An action given on the table, with the pixels that see its points in the current view.
    pub fn act_on_table(&self, action: PickPlace) -> Act {
        let px = |p: [f32; 2]| pixel_of(self.camera(), &self.frame.depth_m, Vector2::new(p[0], p[1]));
        Act { pick_px: px(action.pick_m), place_px: px(action.place_m), action, diagnostics: Diagnostics::default() }
    }

    /// An action given in pixels of the current view, with its points on the table.
    pub fn act_at_pixels(&self, pick_px: [f32; 2], place_px: [f32; 2]) -> Result<Act, LabError> {
        let action = PickPlace::from_pixels(
            self.camera(),
            &self.frame.depth_m,
            Vector2::new(pick_px[0], pick_px[1]),
            Vector2::new(place_px[0], place_px[1]),
        )?;
        Ok(Act { action, pick_px, place_px, diagnostics: Diagnostics::default() })
    }

    /// Asks `policy` for step `step` on the current view, prompted by `demonstration`.
    pub fn decide(
        &self,
        policy: &mut dyn Policy,
        step: usize,
        demonstration: &Demonstration,
    ) -> Result<Decision, LabError> {
        let frame = &self.frame;
        policy.act(&StepContext {
            step,
            observation: Observation { depth_m: &frame.depth_m, mask: &frame.mask, width_px: frame.width_px },
            demonstration,
            camera: self.camera(),
            privileged: &self.sim,
        })
    }

    /// The act a decision asks for: its action on the table where it gave
    /// one, else its pixels read on the current view; with its diagnostics.
    pub fn act_of(&self, decision: Decision) -> Result<Act, LabError> {
        let act = match decision.world {
            Some(action) => Act {
                action,
                pick_px: decision.pick_px,
                place_px: decision.place_px,
                diagnostics: Diagnostics::default(),
            },
            None => self.act_at_pixels(decision.pick_px, decision.place_px)?,
        };
        Ok(Act { diagnostics: decision.diagnostics, ..act })
    }

    /// One step: the pick-and-place (`on_frame` after every simulated
    /// frame), then the view after it; returns the step's record.
    pub fn step(
        &mut self,
        act: Act,
        pick: &PickPlaceConfig,
        on_frame: impl FnMut(&Sim, PickerFrame),
    ) -> Result<StepRecord, LabError> {
        let report = pick_and_place_with(&mut self.sim, &act.action, pick, on_frame)?;
        let observation_depth_m = std::mem::take(&mut self.frame.depth_m);
        self.renderer.render_into(self.sim.cloth(), &mut self.frame);
        Ok(StepRecord {
            observation_depth_m,
            metrics: StepMetrics::measure(&self.sim, &self.frame, report.settled),
            pick_px: act.pick_px,
            place_px: act.place_px,
            action: act.action,
            grasped: report.grasped,
            frames: report.frames,
            positions_after: self.sim.cloth().positions.clone(),
            diagnostics: act.diagnostics,
        })
    }

    /// `step`, telling `observer` of every frame of the motion and then of
    /// the step (`observer.step`); its first error ends the step.
    pub fn step_observed(
        &mut self,
        step: usize,
        act: Act,
        pick: &PickPlaceConfig,
        observer: &mut dyn EpisodeObserver,
    ) -> Result<StepRecord, LabError> {
        let mut failed = None;
        let record = self.step(act, pick, |sim, picker| {
            if failed.is_none() {
                failed = observer.motion(step, sim, &picker).err();
            }
        })?;
        if let Some(e) = failed {
            return Err(LabError::Observer(e));
        }
        observer.step(step, &record, &self.sim, &self.frame)?;
        Ok(record)
    }

    /// Tells `observer` the episode starts here.
    pub fn start_observed(&self, observer: &mut dyn EpisodeObserver) -> Result<(), LabError> {
        Ok(observer.start(&self.sim, &self.frame)?)
    }
}
