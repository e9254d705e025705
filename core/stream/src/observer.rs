//! `RerunObserver`: streams an episode to Rerun as it runs.

use foldsformer_lab::{EpisodeObserver, ObserverError, StepRecord};
use foldsformer_sim::{Camera, Frame, PickerFrame, Sim};
use nalgebra::Vector3;

use crate::episode::{ActionView, EpisodeLog, Map, StreamConfig};

/// Streams every observation, action, heatmap, metric and the motion of
/// each pick-and-place.
#[derive(Debug)]
pub struct RerunObserver {
    rec: Option<rerun::RecordingStream>,
    log: Option<EpisodeLog>,
    camera: Camera,
    config: StreamConfig,
    title: String,
    expert: Vec<Vec<Vector3<f32>>>,
    last_t: f64,
}

impl RerunObserver {
    /// Streams into `rec`; `title` is the first log line (what runs on what).
    pub fn new(rec: rerun::RecordingStream, camera: Camera, config: StreamConfig, title: impl Into<String>) -> Self {
        Self { rec: Some(rec), log: None, camera, config, title: title.into(), expert: Vec::new(), last_t: 0.0 }
    }
}

impl EpisodeObserver for RerunObserver {
    fn expert(&mut self, states: &[Vec<Vector3<f32>>]) {
        self.expert = states.to_vec();
    }

    fn start(&mut self, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        let Some(rec) = self.rec.take() else {
            return Err(ObserverError::new("rerun", "the Rerun stream was already used"));
        };
        let cloth = sim.cloth();
        let mut log =
            EpisodeLog::new(rec, self.camera, cloth.triangles().to_vec(), cloth.spec().spacing_m, self.config.clone());
        log.set_expert(&self.expert);
        log.begin(&self.title).map_err(|e| ObserverError::new("rerun", e.to_string()))?;
        self.last_t = sim.time_s();
        log.observation(0, self.last_t, &frame.depth_m, &cloth.positions)
            .map_err(|e| ObserverError::new("rerun", e.to_string()))?;
        self.log = Some(log);
        Ok(())
    }

    fn motion(&mut self, step: usize, sim: &Sim, picker: &PickerFrame) -> Result<(), ObserverError> {
        let Some(log) = self.log.as_mut() else { return Ok(()) };
        log.motion(step, sim.time_s(), &sim.cloth().positions, picker.picker_m, picker.holding)
            .map_err(|e| ObserverError::new("rerun", e.to_string()))
    }

    fn step(&mut self, step: usize, r: &StepRecord, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        let Some(log) = self.log.as_mut() else {
            return Err(ObserverError::new("rerun", "the Rerun stream was not started"));
        };
        let d = &r.diagnostics;
        let maps: Vec<Map<'_>> = d
            .attention
            .iter()
            .map(|m| Map { name: &m.name, width: m.width, height: m.height, values: &m.values })
            .collect();
        let view = ActionView {
            pick_px: r.pick_px,
            place_px: r.place_px,
            pick_m: r.action.pick_m,
            place_m: r.action.place_m,
            grasped: r.grasped,
            observation_depth_m: &r.observation_depth_m,
            heatmaps: [d.pick_heatmap.as_deref(), d.place_heatmap.as_deref()],
            attention: &maps,
        };
        // The action happened at the time of the observation it answered;
        // the motion is already logged, so the action goes in first.
        log.action(step, self.last_t, &view).map_err(|e| ObserverError::new("rerun", e.to_string()))?;
        self.last_t = sim.time_s();
        log.observation(step + 1, self.last_t, &frame.depth_m, &sim.cloth().positions)
            .map_err(|e| ObserverError::new("rerun", e.to_string()))?;
        let m = &r.metrics;
        for (name, v) in [
            ("mask_area_px", m.mask_area_px as f64),
            ("max_height_mm", f64::from(m.max_height_m) * 1000.0),
            ("frames", f64::from(r.frames)),
            ("policy_ms", d.policy_ms),
        ] {
            log.metric(step + 1, self.last_t, name, v).map_err(|e| ObserverError::new("rerun", e.to_string()))?;
        }
        Ok(())
    }

    fn end(&mut self) -> Result<(), ObserverError> {
        if let Some(log) = self.log.take() {
            log.recording().flush_blocking().map_err(|e| ObserverError::new("rerun", e.to_string()))?;
        }
        Ok(())
    }
}
