//! General demonstrations on disk (interim format, until the MCAP archive
//! of the recording issue replaces it): a folder with `frame_K.png` for
//! K = 0..=steps (16-bit depth, 0.1 mm units) and `demo.json`:
//!
//! ```json
//! { "format": "foldsformer-demo", "version": 1, "task": "double-triangle",
//!   "cloth": { "shape": {"kind": "square", "n": 55}, "spacing_m": 0.00625, "rotate_deg": 0, "center_xy_m": [0, 0] },
//!   "width_px": 224, "depth_png_units_per_m": 10000,
//!   "frames": ["frame_0.png", "frame_1.png", "frame_2.png"],
//!   "subgoal_frames": [0, 1, 1, 2, 2],
//!   "actions": [{ "pick_px": [..], "place_px": [..], "pick_m": [..], "place_m": [..] }, ..],
//!   "program_version": "0.1.0" }
//! ```
//!
//! `demo.json` is written last, through a temporary file: a folder without
//! it is an unfinished demonstration.

use std::fs;
use std::path::Path;

use foldsformer_lab::{DemoAction, Demonstration};
use foldsformer_sim::{ClothSpec, Task};
use serde::{Deserialize, Serialize};

use crate::error::RecordError;
use crate::images::{DEPTH_PNG_UNITS_PER_M, read_depth_png, write_depth_png};

const FORMAT: &str = "foldsformer-demo";
const VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    version: u32,
    task: Task,
    cloth: ClothSpec,
    width_px: u32,
    depth_png_units_per_m: f32,
    frames: Vec<String>,
    subgoal_frames: Vec<usize>,
    actions: Vec<DemoAction>,
    program_version: String,
}

/// Writes a demonstration into `dir` (created if missing).
pub fn write_demo(dir: &Path, demo: &Demonstration) -> Result<(), RecordError> {
    demo.validate().map_err(|e| RecordError::invalid(dir, e.to_string()))?;
    fs::create_dir_all(dir).map_err(RecordError::io(dir))?;
    // Until the new manifest is in place the folder is visibly unfinished.
    let manifest_path = dir.join("demo.json");
    if manifest_path.exists() {
        fs::remove_file(&manifest_path).map_err(RecordError::io(&manifest_path))?;
    }
    let mut frames = Vec::new();
    for (k, f) in demo.frames_m.iter().enumerate() {
        let name = format!("frame_{k}.png");
        write_depth_png(&dir.join(&name), f, demo.width_px)?;
        frames.push(name);
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        task: demo.task,
        cloth: demo.cloth.clone(),
        width_px: demo.width_px,
        depth_png_units_per_m: DEPTH_PNG_UNITS_PER_M,
        frames,
        subgoal_frames: demo.task.subgoal_frames().to_vec(),
        actions: demo.actions.clone(),
        program_version: env!("CARGO_PKG_VERSION").into(),
    };
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| RecordError::invalid(dir, e.to_string()))?;
    let tmp = dir.join("demo.json.tmp");
    fs::write(&tmp, json).map_err(RecordError::io(&tmp))?;
    fs::rename(&tmp, dir.join("demo.json")).map_err(RecordError::io(dir.join("demo.json")))
}

/// Reads a demonstration folder written by `write_demo`.
pub fn read_demo(dir: &Path) -> Result<Demonstration, RecordError> {
    let path = dir.join("demo.json");
    if !dir.is_dir() {
        return Err(RecordError::invalid(dir, "no such demonstration folder: make one with `foldsformer demo make`"));
    }
    let text = fs::read_to_string(&path).map_err(|_| {
        RecordError::invalid(
            &path,
            "missing: this folder holds no finished demonstration (`foldsformer demo make` writes one)",
        )
    })?;
    let m: Manifest = serde_json::from_str(&text)
        .map_err(|e| RecordError::invalid(&path, format!("not a demonstration manifest: {e}")))?;
    if m.format != FORMAT || m.version != VERSION {
        return Err(RecordError::invalid(
            &path,
            format!("format {:?} version {}, expected {FORMAT:?} version {VERSION}", m.format, m.version),
        ));
    }
    if m.depth_png_units_per_m != DEPTH_PNG_UNITS_PER_M {
        return Err(RecordError::invalid(
            &path,
            format!("depth units {} per m, expected {DEPTH_PNG_UNITS_PER_M}", m.depth_png_units_per_m),
        ));
    }
    if m.subgoal_frames != m.task.subgoal_frames() {
        return Err(RecordError::invalid(
            &path,
            format!("subgoal_frames {:?}, but {} uses {:?}", m.subgoal_frames, m.task, m.task.subgoal_frames()),
        ));
    }
    let mut frames_m = Vec::with_capacity(m.frames.len());
    for name in &m.frames {
        if name.contains('/') || name.contains('\\') || name.contains("..") {
            return Err(RecordError::invalid(&path, format!("frame name {name:?} must be a plain file name")));
        }
        frames_m.push(read_depth_png(&dir.join(name), m.width_px)?);
    }
    let demo = Demonstration { task: m.task, cloth: m.cloth, width_px: m.width_px, frames_m, actions: m.actions };
    demo.validate().map_err(|e| RecordError::invalid(&path, e.to_string()))?;
    Ok(demo)
}
