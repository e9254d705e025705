//! Files dropped on the window: an evaluation run (its report and its
//! `.mcap` archives) to open in the Evaluation view. On the desktop a
//! dropped folder, or the folder of dropped files, is opened where it is;
//! in the browser, which has no folders, the dropped files are read into
//! memory and provided to the readers (`foldsformer_record::files`) under a
//! folder of their own, `dropped files N`, which the view then opens the
//! same way. A file the desktop gives without a path on disk goes the
//! browser's way.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use egui::DroppedFileHandle;

use crate::browser::RunPaths;

/// What a drop became, once read.
#[derive(Debug, Clone, PartialEq)]
pub enum Dropped {
    /// Runs to open (two folders dropped at once are A and B).
    Runs(Vec<RunPaths>),
    /// An archive of `foldsformer act` (its path, and the archive as read), for the Capture view.
    Capture(PathBuf, Box<foldsformer_record::archive::ArchivedEpisode>),
    /// The files could not be read.
    Failed(String),
}

/// Drops on their way from the window to the Evaluation view (the browser
/// reads files asynchronously).
#[derive(Debug, Default)]
pub struct Drops {
    arrived: Arc<Mutex<Vec<Dropped>>>,
    count: usize,
}

/// The folder dropped file `n` is provided under.
fn memory_folder(n: usize) -> PathBuf {
    PathBuf::from(format!("dropped files {n}"))
}

/// The message for a dropped file that cannot be read.
fn unreadable(path: &Path, e: &str) -> String {
    format!("cannot read the dropped {}: {e}", path.display())
}

/// `bytes` as an archive of `foldsformer act` (one with a capture), if they are one.
fn capture_archive(bytes: &[u8], path: &Path) -> Option<Box<foldsformer_record::archive::ArchivedEpisode>> {
    foldsformer_record::archive::read_archive_bytes(bytes, path).ok().filter(|e| e.capture.is_some()).map(Box::new)
}

/// Provides `files` (names and bytes) under a new folder; the run there,
/// or the capture archive that is the one file dropped.
fn provide(dir: &Path, files: Vec<(PathBuf, Vec<u8>)>) -> Dropped {
    if let [(name, bytes)] = files.as_slice()
        && name.extension().is_some_and(|e| e == "mcap")
        && let Some(episode) = capture_archive(bytes, name)
    {
        let path = dir.join(name.file_name().map(PathBuf::from).unwrap_or_else(|| name.clone()));
        return Dropped::Capture(path, episode);
    }
    if !files.iter().any(|(name, _)| name.extension().is_some_and(|e| e == "json")) {
        return Dropped::Failed(format!(
            "the {} dropped files hold no report (a .json): drop an evaluation's report.json together with its \
             .mcap archives (`eval --archive DIR --out DIR/report.json` writes both into DIR)",
            files.len()
        ));
    }
    for (name, bytes) in files {
        // Only the file's name: browsers give no folders.
        let name = name.file_name().map(PathBuf::from).unwrap_or(name);
        foldsformer_record::files::provide(&dir.join(name), bytes);
    }
    Dropped::Runs(vec![RunPaths { dir: dir.to_path_buf(), report: None }])
}

impl Drops {
    /// Takes in the files of one drop.
    pub fn receive(&mut self, files: Vec<DroppedFileHandle>, ctx: &egui::Context) {
        if files.is_empty() {
            return;
        }
        self.count += 1;
        let dir = memory_folder(self.count);
        #[cfg(not(target_arch = "wasm32"))]
        {
            let _ = ctx;
            let (on_disk, in_memory): (Vec<_>, Vec<_>) =
                files.into_iter().partition(|f| f.path().is_absolute() && f.path().exists());
            let mut runs: Vec<RunPaths> = Vec::new();
            let mut out = Vec::new();
            for f in &on_disk {
                let p = f.path();
                if p.extension().is_some_and(|e| e == "mcap")
                    && let Some(episode) = std::fs::read(p).ok().and_then(|b| capture_archive(&b, p))
                {
                    out.push(Dropped::Capture(p.to_path_buf(), episode));
                    continue;
                }
                let run = if p.is_dir() {
                    RunPaths { dir: p.to_path_buf(), report: None }
                } else {
                    let parent = p.parent().unwrap_or(Path::new(".")).to_path_buf();
                    let report = p.extension().is_some_and(|e| e == "json").then(|| p.to_path_buf());
                    RunPaths { dir: parent, report }
                };
                match runs.iter_mut().find(|r| r.dir == run.dir) {
                    Some(r) => r.report = r.report.take().or(run.report),
                    None => runs.push(run),
                }
            }
            if !runs.is_empty() {
                out.push(Dropped::Runs(runs));
            }
            if !in_memory.is_empty() {
                let read: Result<Vec<_>, String> = in_memory
                    .iter()
                    .map(|f| {
                        let p = f.path();
                        f.bytes().map(|b| (p.to_path_buf(), b)).map_err(|e| unreadable(p, &e))
                    })
                    .collect();
                out.push(read.map_or_else(Dropped::Failed, |files| provide(&dir, files)));
            }
            if let Ok(mut a) = self.arrived.lock() {
                a.extend(out);
            }
        }
        #[cfg(target_arch = "wasm32")]
        {
            let arrived = self.arrived.clone();
            let ctx = ctx.clone();
            wasm_bindgen_futures::spawn_local(async move {
                let read: Result<Vec<_>, String> = async {
                    let mut read = Vec::new();
                    for f in &files {
                        let b = f.bytes_async().await.map_err(|e| unreadable(f.path(), &e))?;
                        read.push((f.path().to_path_buf(), b));
                    }
                    Ok(read)
                }
                .await;
                let out = read.map_or_else(Dropped::Failed, |files| provide(&dir, files));
                if let Ok(mut a) = arrived.lock() {
                    a.push(out);
                }
                ctx.request_repaint();
            });
        }
    }

    /// What has been read since the last call.
    pub fn take(&mut self) -> Vec<Dropped> {
        self.arrived.lock().map(|mut a| std::mem::take(&mut *a)).unwrap_or_default()
    }
}
