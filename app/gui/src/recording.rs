//! What the workbench records: every episode (from a reset to the next)
//! archived as MCAP, and streamed to Rerun when asked, through the same
//! observers the command line uses. A recording that fails stops with a
//! message; it never costs the user an action.

use std::path::PathBuf;

use foldsformer_lab::{EpisodeObserver, Observers, StepRecord};
use foldsformer_record::archive::{ArchiveObserver, RunInfo};
use foldsformer_sim::{Camera, ClothSpec, Frame, PickerFrame, Sim};
#[cfg(not(target_arch = "wasm32"))]
pub use foldsformer_stream::Target;
#[cfg(not(target_arch = "wasm32"))]
use foldsformer_stream::{RerunObserver, StreamConfig, Streamer};

/// In the browser there is no Rerun stream (the viewer is a separate program).
#[cfg(target_arch = "wasm32")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// No stream.
    Off,
}

#[cfg(target_arch = "wasm32")]
impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("off (not in the browser)")
    }
}

/// The run id of a workbench session.
pub(crate) fn session_run_id() -> String {
    #[cfg(not(target_arch = "wasm32"))]
    return foldsformer_stream::run_id("gui", "session");
    #[cfg(target_arch = "wasm32")]
    return "browser".to_string();
}

/// Where the workbench's recordings go.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSettings {
    /// Folder of the episode archives (`None`: no archive).
    pub archive_dir: Option<PathBuf>,
    /// The Rerun target.
    pub rerun: Target,
}

/// The episode being recorded.
pub(crate) struct Recorder {
    settings: RecordingSettings,
    #[cfg(not(target_arch = "wasm32"))]
    streamer: Streamer,
    run_id: String,
    camera: Camera,
    episode: usize,
    current: Option<Observers<'static>>,
    archive: Option<PathBuf>,
}

impl Recorder {
    pub(crate) fn new(settings: RecordingSettings, run_id: &str, camera: Camera) -> Result<Self, String> {
        Ok(Self {
            #[cfg(not(target_arch = "wasm32"))]
            streamer: Streamer::open(&settings.rerun, run_id, std::path::Path::new("recordings"))
                .map_err(|e| e.to_string())?,
            settings,
            run_id: run_id.to_string(),
            camera,
            episode: 0,
            current: None,
            archive: None,
        })
    }

    /// Where things go, for the Recording panel.
    pub(crate) fn describe(&self) -> String {
        let archive = match (&self.archive, &self.settings.archive_dir) {
            (Some(p), _) => format!("archive: {}", p.display()),
            (None, Some(d)) => format!("archive: {} (from the next reset)", d.display()),
            (None, None) => "archive: off".to_string(),
        };
        #[cfg(not(target_arch = "wasm32"))]
        let rerun = match (self.streamer.saved(), self.streamer.web_viewer()) {
            (Some(p), _) => format!("Rerun: {}", p.display()),
            (_, Some(u)) => format!("Rerun: {u}"),
            _ => format!("Rerun: {}", self.settings.rerun),
        };
        #[cfg(target_arch = "wasm32")]
        let rerun = format!("Rerun: {}", self.settings.rerun);
        format!("{archive}; {rerun}")
    }

    /// Closes the episode being recorded; a message if that failed.
    pub(crate) fn end(&mut self) -> Option<String> {
        let r = self.current.take().map(|mut o| o.end());
        self.archive = None;
        match r {
            Some(Err(e)) => Some(format!("the recording could not be closed: {e}")),
            _ => None,
        }
    }

    /// Starts recording a new episode from this state.
    pub(crate) fn begin(
        &mut self,
        sim: &Sim,
        frame: &Frame,
        cloth: &ClothSpec,
        policy: &str,
        branch: Option<&(String, usize)>,
    ) -> Option<String> {
        #[cfg_attr(target_arch = "wasm32", allow(unused_mut))]
        let mut warning = self.end();
        self.episode += 1;
        let mut observers = Observers::default();
        if let Some(dir) = &self.settings.archive_dir {
            let path = dir.join(&self.run_id).join(format!("episode-{:03}.mcap", self.episode));
            let run = RunInfo {
                command: "gui".into(),
                task: None,
                cloth: serde_json::to_string(cloth).unwrap_or_default(),
                seed: 0,
                policy: policy.to_string(),
                checkpoint: policy.rsplit_once('@').map(|(_, d)| d.to_string()),
                program_version: env!("CARGO_PKG_VERSION").into(),
                extra: [("run_id".to_string(), self.run_id.clone())]
                    .into_iter()
                    .chain(branch.into_iter().flat_map(|(parent, step)| {
                        [("parent".to_string(), parent.clone()), ("parent_step".to_string(), step.to_string())]
                    }))
                    .collect(),
            };
            observers.0.push(Box::new(ArchiveObserver::new(&path, run, self.camera)));
            self.archive = Some(path);
        }
        #[cfg(not(target_arch = "wasm32"))]
        let name = format!("workbench episode {}: {}", self.episode, cloth.shape);
        #[cfg(not(target_arch = "wasm32"))]
        match self.streamer.recording(&format!("{:03}", self.episode), &name) {
            Ok(Some(rec)) => {
                observers.0.push(Box::new(RerunObserver::new(rec, self.camera, StreamConfig::default(), name)))
            }
            Ok(None) => {}
            Err(e) => warning = Some(format!("not streamed to Rerun: {e}")),
        }
        if let Err(e) = observers.start(sim, frame) {
            self.archive = None;
            return Some(format!("not recorded: {e}"));
        }
        self.current = Some(observers);
        warning
    }

    pub(crate) fn motion(&mut self, step: usize, sim: &Sim, picker: &PickerFrame) -> Option<String> {
        let e = self.current.as_mut()?.motion(step, sim, picker).err()?;
        self.current = None;
        self.archive = None;
        Some(format!("the recording stopped: {e}"))
    }

    pub(crate) fn step(&mut self, step: usize, record: &StepRecord, sim: &Sim, frame: &Frame) -> Option<String> {
        let e = self.current.as_mut()?.step(step, record, sim, frame).err()?;
        self.current = None;
        self.archive = None;
        Some(format!("the recording stopped: {e}"))
    }

    /// Changes where recordings go (from the next reset).
    pub(crate) fn set(&mut self, settings: RecordingSettings) -> Result<(), String> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            self.streamer = Streamer::open(&settings.rerun, &self.run_id, std::path::Path::new("recordings"))
                .map_err(|e| e.to_string())?;
        }
        self.end();
        self.settings = settings;
        Ok(())
    }
}
