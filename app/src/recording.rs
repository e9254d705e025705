//! What every command that runs episodes shares: where its archives go,
//! its run id, and Ctrl-C.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use anyhow::{Context, Result};
use clap::Args;

/// `--archive DIR|off`.
#[derive(Debug, Clone, Args)]
pub struct ArchiveArgs {
    /// Folder for the MCAP archive of every episode run (`off`: none)
    /// [default: recordings/RUN-ID/].
    #[arg(long)]
    pub archive: Option<String>,
}

impl ArchiveArgs {
    /// The archive folder for `run_id`, or `None` when off.
    pub fn dir(&self, run_id: &str) -> Option<PathBuf> {
        match self.archive.as_deref() {
            Some("off") => None,
            Some(dir) => Some(PathBuf::from(dir)),
            None => Some(PathBuf::from("recordings").join(run_id)),
        }
    }
}

pub use foldsformer_stream::run_id;

static INTERRUPT: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The Ctrl-C flag: the first Ctrl-C sets it (the command finishes its
/// step and saves what it has), a second one exits at once.
pub fn interrupt_flag() -> Result<Arc<AtomicBool>> {
    if let Some(f) = INTERRUPT.get() {
        return Ok(f.clone());
    }
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            eprintln!("interrupted twice: stopping at once");
            std::process::exit(130);
        }
        eprintln!("interrupted: finishing the current step and saving (Ctrl-C again to stop at once)");
    })
    .context("cannot install the Ctrl-C handler")?;
    Ok(INTERRUPT.get_or_init(|| flag).clone())
}

/// `--rerun TARGET` and `--motion-fps`.
#[derive(Debug, Clone, Args)]
pub struct RerunArgs {
    /// Where the Rerun recording goes: off, save[:PATH.rrd], spawn, connect[:URL] or serve
    /// [default: save to recordings/RUN-ID.rrd; the FOLDSFORMER_RERUN variable sets another].
    #[arg(long, default_value = "save", env = "FOLDSFORMER_RERUN")]
    pub rerun: foldsformer_stream::Target,
    /// Frames of each pick-and-place motion streamed per simulated second (0: only the states between actions)
    /// [default: 25 for one episode; 0 for commands that run many].
    #[arg(long)]
    pub motion_fps: Option<f64>,
}

impl RerunArgs {
    /// Opens the target for `run_id`.
    pub fn open(&self, run_id: &str) -> Result<foldsformer_stream::Streamer> {
        if let Some(f) = self.motion_fps.filter(|f| !f.is_finite() || *f < 0.0) {
            anyhow::bail!("--motion-fps {f}: give 0 (off) or a positive number of frames per second");
        }
        open_stream(&self.rerun, run_id)
    }

    /// The stream's settings; `many`: the command runs many episodes (their
    /// motion is off unless asked for, to keep the file small).
    pub fn config(&self, many: bool) -> foldsformer_stream::StreamConfig {
        let default = foldsformer_stream::StreamConfig::default();
        let motion_fps = self.motion_fps.unwrap_or(if many { 0.0 } else { default.motion_fps });
        foldsformer_stream::StreamConfig { motion_fps, ..default }
    }
}

/// Opens `target` for `run_id` (`save` defaults to recordings/RUN-ID.rrd)
/// and, for `serve`, says where the web viewer is.
pub fn open_stream(target: &foldsformer_stream::Target, run_id: &str) -> Result<foldsformer_stream::Streamer> {
    let s = foldsformer_stream::Streamer::open(target, run_id, std::path::Path::new("recordings"))?;
    if let Some(url) = s.web_viewer() {
        eprintln!("Rerun web viewer: {url}");
    }
    Ok(s)
}

/// Ends a command's stream: writes the file out and says where it is; for
/// `serve`, keeps serving until Ctrl-C.
pub fn close_stream(streamer: foldsformer_stream::Streamer, interrupted: bool) -> Result<()> {
    streamer.flush()?;
    if let Some(p) = streamer.saved() {
        say!("recording: {} (open it with `rerun {}`)", p.display(), p.display());
    }
    if let Some(url) = streamer.web_viewer() {
        if !interrupted && streamer.recordings() > 0 {
            eprintln!("serving the recording at {url}; press Ctrl-C to stop");
            let flag = interrupt_flag()?;
            while !flag.load(Ordering::SeqCst) {
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
        }
    }
    drop(streamer);
    Ok(())
}
