//! An `EpisodeObserver` that archives the episode as it runs.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use foldsformer_lab::{EpisodeObserver, ObserverError, StepRecord};
use foldsformer_sim::{Camera, Frame, Sim};

use super::write::{ActionRecord, EpisodeArchive, RunInfo};
use crate::error::RecordError;

/// Archives every step into one MCAP file.
#[derive(Debug)]
pub struct ArchiveObserver {
    archive: Option<EpisodeArchive>,
    path: PathBuf,
    finished: Option<PathBuf>,
    run: RunInfo,
    camera: Camera,
    last_t: f64,
    interrupt: Option<Arc<AtomicBool>>,
    /// Archive in memory (`finish_bytes`), not to `path`.
    memory: bool,
    /// A finished archive in memory, until `finish_bytes` takes it.
    bytes: Option<Vec<u8>>,
}

impl ArchiveObserver {
    /// Will write `path` (as `path.part` until `finish`).
    pub fn new(path: &Path, run: RunInfo, camera: Camera) -> Self {
        Self {
            archive: None,
            path: path.to_path_buf(),
            finished: None,
            run,
            camera,
            last_t: 0.0,
            interrupt: None,
            memory: false,
            bytes: None,
        }
    }

    /// Will archive in memory (the browser); `name` names it in errors.
    pub fn in_memory(name: &Path, run: RunInfo, camera: Camera) -> Self {
        Self { memory: true, ..Self::new(name, run, camera) }
    }

    /// Closes an archive made `in_memory` (if `finish` or the episode's
    /// end has not) and takes the file's bytes.
    pub fn finish_bytes(&mut self) -> Result<Vec<u8>, RecordError> {
        self.finish()?;
        self.bytes.take().ok_or_else(|| {
            RecordError::invalid(&self.path, "no archive in memory: it was not started, or its bytes were taken")
        })
    }

    /// Stops the episode before its next step once `flag` is set (Ctrl-C).
    pub fn with_interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// Closes the archive with the steps completed so far (`end` does this
    /// when the episode ends): the file then reads as a whole archive (in
    /// memory: `finish_bytes` then gives it; this returns `None`).
    pub fn finish(&mut self) -> Result<Option<PathBuf>, RecordError> {
        if let Some(a) = self.archive.take() {
            if self.memory {
                self.bytes = Some(a.finish_bytes()?);
            } else {
                self.finished = Some(a.finish()?);
            }
        }
        Ok(self.finished.clone())
    }
}

impl EpisodeObserver for ArchiveObserver {
    fn start(&mut self, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        let a = if self.memory {
            EpisodeArchive::in_memory(&self.path, &self.run, &self.camera)
        } else {
            EpisodeArchive::create(&self.path, &self.run, &self.camera)
        };
        let mut a = a.map_err(|e| ObserverError::new("archive", e))?;
        self.last_t = sim.time_s();
        a.solver_state(self.last_t, &sim.solver_state_bytes()).map_err(|e| ObserverError::new("archive", e))?;
        a.observation(0, self.last_t, frame, &sim.cloth().positions).map_err(|e| ObserverError::new("archive", e))?;
        self.archive = Some(a);
        Ok(())
    }

    fn step(&mut self, step: usize, r: &StepRecord, sim: &Sim, frame: &Frame) -> Result<(), ObserverError> {
        let Some(a) = self.archive.as_mut() else {
            return Err(ObserverError::new("archive", "the archive was not started"));
        };
        let action =
            ActionRecord { step, pick_px: r.pick_px, place_px: r.place_px, action: r.action, grasped: r.grasped };
        let d = &r.diagnostics;
        let attention: Vec<(String, u32, Vec<f32>)> =
            d.attention.iter().map(|m| (m.name.clone(), m.width, m.values.clone())).collect();
        a.action(self.last_t, &action, [d.pick_heatmap.as_deref(), d.place_heatmap.as_deref()], &attention)
            .map_err(|e| ObserverError::new("archive", e))?;
        self.last_t = sim.time_s();
        a.solver_state(self.last_t, &sim.solver_state_bytes()).map_err(|e| ObserverError::new("archive", e))?;
        a.observation(step + 1, self.last_t, frame, &sim.cloth().positions)
            .map_err(|e| ObserverError::new("archive", e))?;
        let mut metrics = serde_json::to_value(r.metrics).map_err(|e| ObserverError::new("archive", e))?;
        if let Some(m) = metrics.as_object_mut() {
            m.insert("frames".into(), r.frames.into());
            m.insert("policy_ms".into(), d.policy_ms.into());
        }
        a.end_step(step, self.last_t, metrics).map_err(|e| ObserverError::new("archive", e))
    }

    fn stop(&mut self) -> bool {
        self.interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
    }

    fn end(&mut self) -> Result<(), ObserverError> {
        self.finish().map(|_| ()).map_err(|e| ObserverError::new("archive", e))
    }
}
