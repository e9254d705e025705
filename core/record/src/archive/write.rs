//! Writing an episode archive, step by step.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use foldsformer_sim::{Camera, Frame, PickPlace};
use foxglove::Encode;
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{
    CameraCalibration, PackedElementField, PointCloud, Pose, Quaternion, RawImage, Timestamp, Vector3 as FoxVector3,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The message encoding of the solver-state channel (bytes of our own form).
pub const SOLVER_STATE_ENCODING: &str = "application/x-foldsformer-solver-state";

use super::{RUN_METADATA, topics};
use crate::error::RecordError;

/// The run an episode belongs to, stored as MCAP metadata (every value a string).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// What made it: `eval`, `demo`, `datagen`, `run`, `sim-fold`.
    pub command: String,
    /// The task, if any.
    pub task: Option<String>,
    /// The cloth (its JSON).
    pub cloth: String,
    /// The episode's seed.
    pub seed: u64,
    /// The policy's name.
    pub policy: String,
    /// The checkpoint's weights digest, for learned policies.
    pub checkpoint: Option<String>,
    /// This program's version.
    pub program_version: String,
    /// Anything else (the simulator and picker settings as JSON, ...).
    pub extra: BTreeMap<String, String>,
}

impl RunInfo {
    /// As a string map.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert("command".into(), self.command.clone());
        if let Some(t) = &self.task {
            m.insert("task".into(), t.clone());
        }
        m.insert("cloth".into(), self.cloth.clone());
        m.insert("seed".into(), self.seed.to_string());
        m.insert("policy".into(), self.policy.clone());
        if let Some(c) = &self.checkpoint {
            m.insert("checkpoint".into(), c.clone());
        }
        m.insert("program_version".into(), self.program_version.clone());
        m
    }

    /// From a string map (unknown keys go to `extra`).
    pub fn from_map(mut m: BTreeMap<String, String>) -> Self {
        let mut take = |k: &str| m.remove(k);
        Self {
            command: take("command").unwrap_or_default(),
            task: take("task"),
            cloth: take("cloth").unwrap_or_default(),
            seed: take("seed").and_then(|s| s.parse().ok()).unwrap_or(0),
            policy: take("policy").unwrap_or_default(),
            checkpoint: take("checkpoint"),
            program_version: take("program_version").unwrap_or_default(),
            extra: m,
        }
    }
}

/// One action, as the `/actions` channel stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionRecord {
    /// The step (0-based).
    pub step: usize,
    /// Pick pixel (column, row) in the observation.
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// The executed action on the table (m).
    pub action: PickPlace,
    /// The grasped particle; `None` for a miss.
    pub grasped: Option<usize>,
}

const ACTION_SCHEMA: &str = r#"{"title":"foldsformer.Action","type":"object","properties":{"step":{"type":"integer"},"pick_px":{"type":"array","items":{"type":"number"},"description":"pick pixel (column, row)"},"place_px":{"type":"array","items":{"type":"number"}},"action":{"type":"object","description":"pick and place points on the table (m)"},"grasped":{"type":["integer","null"],"description":"grasped particle index; null for a miss"}},"required":["step","pick_px","place_px","action"]}"#;
const METRICS_SCHEMA: &str = r#"{"title":"foldsformer.StepMetrics","type":"object","properties":{"step":{"type":"integer"},"metrics":{"type":"object","description":"per-step measures: mask_area_px, max_height_m, settled, and any the command adds (mean_mm, ...)"}},"required":["step","metrics"]}"#;

/// An archive being written (to `NAME.part`, renamed on `finish`).
pub struct EpisodeArchive {
    writer: mcap::Writer<Sink>,
    path: PathBuf,
    part: PathBuf,
    channels: BTreeMap<&'static str, u16>,
    seq: u32,
    width_px: u32,
    steps: usize,
}

impl std::fmt::Debug for EpisodeArchive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpisodeArchive").field("path", &self.path).field("steps", &self.steps).finish_non_exhaustive()
    }
}

/// Simulated seconds as log-time nanoseconds (negative times clamp to 0).
fn to_ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

fn stamp(t_ns: u64) -> Option<Timestamp> {
    Some(Timestamp::new((t_ns / 1_000_000_000) as u32, (t_ns % 1_000_000_000) as u32))
}

/// Where an archive is written: a file (named `.part` until finished), or
/// memory (the browser, which has no files).
enum Sink {
    File(BufWriter<File>),
    Memory(Cursor<Vec<u8>>),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(buf),
            Sink::Memory(m) => m.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Memory(m) => m.flush(),
        }
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match self {
            Sink::File(f) => f.seek(pos),
            Sink::Memory(m) => m.seek(pos),
        }
    }
}

impl EpisodeArchive {
    /// Starts the archive `path` with the run's metadata and the camera.
    pub fn create(path: &Path, run: &RunInfo, camera: &Camera) -> Result<Self, RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).map_err(RecordError::io(dir))?;
        }
        let part = path.with_extension("mcap.part");
        let file = File::create(&part).map_err(RecordError::io(&part))?;
        Self::start(Sink::File(BufWriter::new(file)), path, part, run, camera)
    }

    /// The same archive built in memory (`finish_bytes` gives the file's
    /// bytes); `name` names it in errors.
    pub fn in_memory(name: &Path, run: &RunInfo, camera: &Camera) -> Result<Self, RecordError> {
        Self::start(Sink::Memory(Cursor::new(Vec::new())), name, name.to_path_buf(), run, camera)
    }

    fn start(sink: Sink, path: &Path, part: PathBuf, run: &RunInfo, camera: &Camera) -> Result<Self, RecordError> {
        let mcap_err = |e: mcap::McapError| RecordError::invalid(&part, format!("cannot write MCAP: {e}"));
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(format!("foldsformer {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(None)
            .create(sink)
            .map_err(mcap_err)?;
        writer
            .write_metadata(&mcap::records::Metadata { name: RUN_METADATA.into(), metadata: run.to_map() })
            .map_err(mcap_err)?;
        let mut channels = BTreeMap::new();
        let mut add_proto = |writer: &mut mcap::Writer<Sink>,
                             topic: &'static str,
                             schema: Option<foxglove::Schema>|
         -> Result<(), RecordError> {
            let schema = schema.ok_or_else(|| RecordError::invalid(&part, "a Foxglove schema is missing"))?;
            let sid = writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(mcap_err)?;
            let cid = writer.add_channel(sid, topic, "protobuf", &BTreeMap::new()).map_err(mcap_err)?;
            channels.insert(topic, cid);
            Ok(())
        };
        add_proto(&mut writer, topics::CALIBRATION, CameraCalibration::get_schema())?;
        for t in
            [topics::DEPTH, topics::MASK, topics::RGB, topics::PICK_HEATMAP, topics::PLACE_HEATMAP, topics::ATTENTION]
        {
            add_proto(&mut writer, t, RawImage::get_schema())?;
        }
        add_proto(&mut writer, topics::PARTICLES, PointCloud::get_schema())?;
        for (topic, name, schema) in [
            (topics::ACTIONS, "foldsformer.Action", ACTION_SCHEMA),
            (topics::METRICS, "foldsformer.StepMetrics", METRICS_SCHEMA),
        ] {
            let sid = writer.add_schema(name, "jsonschema", schema.as_bytes()).map_err(mcap_err)?;
            let cid = writer.add_channel(sid, topic, "json", &BTreeMap::new()).map_err(mcap_err)?;
            channels.insert(topic, cid);
        }
        // Bytes of our own form, without a schema (ids start at 1; 0 is none).
        let cid =
            writer.add_channel(0, topics::SOLVER_STATE, SOLVER_STATE_ENCODING, &BTreeMap::new()).map_err(mcap_err)?;
        channels.insert(topics::SOLVER_STATE, cid);
        let mut a =
            Self { writer, path: path.to_path_buf(), part, channels, seq: 0, width_px: camera.width_px, steps: 0 };
        let (f, c) = (f64::from(camera.focal_px()), f64::from(camera.center_px()));
        let calib = CameraCalibration {
            timestamp: stamp(0),
            frame_id: "camera".into(),
            width: camera.width_px,
            height: camera.width_px,
            distortion_model: String::new(),
            d: vec![],
            k: vec![f, 0.0, c, 0.0, f, c, 0.0, 0.0, 1.0],
            r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: vec![f, 0.0, c, 0.0, 0.0, f, c, 0.0, 0.0, 0.0, 1.0, 0.0],
        };
        a.proto(topics::CALIBRATION, 0, &calib)?;
        Ok(a)
    }

    fn raw(&mut self, topic: &'static str, t_ns: u64, data: &[u8]) -> Result<(), RecordError> {
        let channel_id = self.channels[topic];
        self.seq += 1;
        let header =
            mcap::records::MessageHeader { channel_id, sequence: self.seq, log_time: t_ns, publish_time: t_ns };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| RecordError::invalid(&self.part, format!("cannot write MCAP: {e}")))
    }

    fn proto<M: Encode>(&mut self, topic: &'static str, t_ns: u64, msg: &M) -> Result<(), RecordError> {
        let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(1024));
        msg.encode(&mut buf).map_err(|e| RecordError::invalid(&self.part, format!("cannot encode {topic}: {e}")))?;
        self.raw(topic, t_ns, &buf)
    }

    #[allow(clippy::too_many_arguments)]
    fn image(
        &mut self,
        topic: &'static str,
        t_ns: u64,
        frame_id: &str,
        w: u32,
        encoding: &str,
        bpp: u32,
        data: Vec<u8>,
    ) -> Result<(), RecordError> {
        let img = RawImage {
            timestamp: stamp(t_ns),
            frame_id: frame_id.into(),
            width: w,
            height: data.len() as u32 / (w * bpp).max(1),
            encoding: encoding.into(),
            step: w * bpp,
            data: data.into(),
        };
        self.proto(topic, t_ns, &img)
    }

    /// Observation `k` (the view before action `k`) at simulated time `t_s`.
    pub fn observation(
        &mut self,
        k: usize,
        t_s: f64,
        frame: &Frame,
        positions: &[Vector3<f32>],
    ) -> Result<(), RecordError> {
        let t = to_ns(t_s);
        let w = frame.width_px;
        let id = format!("observation {k}");
        self.image(topics::DEPTH, t, &id, w, "32FC1", 4, frame.depth_m.iter().flat_map(|d| d.to_le_bytes()).collect())?;
        self.image(topics::MASK, t, &id, w, "mono8", 1, frame.mask.iter().map(|&m| if m { 255 } else { 0 }).collect())?;
        self.image(topics::RGB, t, &id, w, "rgb8", 3, frame.rgb.clone())?;
        let field = |name: &str, offset: u32| PackedElementField {
            name: name.into(),
            offset,
            r#type: NumericType::Float32 as i32,
        };
        let cloud = PointCloud {
            timestamp: stamp(t),
            frame_id: "world".into(),
            // The identity pose: without one, `rerun mcap convert` writes
            // null translations that `rerun rrd verify` rejects.
            pose: Some(Pose {
                position: Some(FoxVector3 { x: 0.0, y: 0.0, z: 0.0 }),
                orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
            }),
            point_stride: 12,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            data: positions.iter().flat_map(|p| [p.x, p.y, p.z]).flat_map(f32::to_le_bytes).collect::<Vec<u8>>().into(),
        };
        self.proto(topics::PARTICLES, t, &cloud)
    }

    /// The solver's state at observation `k` (`SolverState::to_bytes`),
    /// written before the observation itself.
    pub fn solver_state(&mut self, t_s: f64, bytes: &[u8]) -> Result<(), RecordError> {
        self.raw(topics::SOLVER_STATE, to_ns(t_s), bytes)
    }

    /// Action `a.step`, chosen at simulated time `t_s`, with the policy's
    /// heatmaps (image-sized probabilities) and attention maps.
    pub fn action(
        &mut self,
        t_s: f64,
        a: &ActionRecord,
        heatmaps: [Option<&[f32]>; 2],
        attention: &[(String, u32, Vec<f32>)],
    ) -> Result<(), RecordError> {
        let t = to_ns(t_s);
        let json = serde_json::to_vec(a).map_err(|e| RecordError::invalid(&self.part, e.to_string()))?;
        self.raw(topics::ACTIONS, t, &json)?;
        let w = self.width_px;
        for (topic, map) in [(topics::PICK_HEATMAP, heatmaps[0]), (topics::PLACE_HEATMAP, heatmaps[1])] {
            if let Some(map) = map {
                let side = (map.len() as f64).sqrt().round() as u32;
                let bytes = map.iter().map(|p| (p.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
                self.image(
                    topic,
                    t,
                    &format!("step {}", a.step),
                    if side * side == map.len() as u32 { side } else { w },
                    "mono8",
                    1,
                    bytes,
                )?;
            }
        }
        for (name, width, values) in attention {
            self.image(
                topics::ATTENTION,
                t,
                name,
                *width,
                "32FC1",
                4,
                values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            )?;
        }
        Ok(())
    }

    /// Ends step `step` with its metrics (any JSON object), at simulated
    /// time `t_s`, and closes the chunk: the step is now readable even if
    /// the program dies.
    pub fn end_step(&mut self, step: usize, t_s: f64, metrics: serde_json::Value) -> Result<(), RecordError> {
        let t = to_ns(t_s);
        let json = serde_json::to_vec(&serde_json::json!({ "step": step, "metrics": metrics }))
            .map_err(|e| RecordError::invalid(&self.part, e.to_string()))?;
        self.raw(topics::METRICS, t, &json)?;
        self.writer.flush().map_err(|e| RecordError::invalid(&self.part, format!("cannot write MCAP: {e}")))?;
        self.steps += 1;
        Ok(())
    }

    /// A real capture that the archived view was made from (`foldsformer
    /// act`): its depth (m, `32FC1`), mask, intrinsics and the answer (JSON),
    /// on the `/capture/...` topics.
    pub fn capture(
        &mut self,
        intrinsics: &foldsformer_sim::Intrinsics,
        depth_m: &[f32],
        mask: &[bool],
        answer: &serde_json::Value,
    ) -> Result<(), RecordError> {
        let mcap_err = |e: mcap::McapError| RecordError::invalid(&self.part, format!("cannot write MCAP: {e}"));
        for topic in [topics::CAPTURE_CALIBRATION, topics::CAPTURE_DEPTH, topics::CAPTURE_MASK] {
            let schema = if topic == topics::CAPTURE_CALIBRATION {
                CameraCalibration::get_schema()
            } else {
                RawImage::get_schema()
            }
            .ok_or_else(|| RecordError::invalid(&self.part, "a Foxglove schema is missing"))?;
            let sid = self.writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(mcap_err)?;
            let cid = self.writer.add_channel(sid, topic, "protobuf", &BTreeMap::new()).map_err(mcap_err)?;
            self.channels.insert(topic, cid);
        }
        let sid = self
            .writer
            .add_schema("foldsformer.CaptureAnswer", "jsonschema", b"{\"type\":\"object\"}")
            .map_err(mcap_err)?;
        let cid = self.writer.add_channel(sid, topics::CAPTURE_ANSWER, "json", &BTreeMap::new()).map_err(mcap_err)?;
        self.channels.insert(topics::CAPTURE_ANSWER, cid);
        let k = intrinsics;
        let calib = CameraCalibration {
            timestamp: stamp(0),
            frame_id: "capture".into(),
            width: k.width_px,
            height: k.height_px,
            distortion_model: String::new(),
            d: vec![],
            k: vec![k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
            r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: vec![k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        };
        self.proto(topics::CAPTURE_CALIBRATION, 0, &calib)?;
        let w = k.width_px;
        self.image(
            topics::CAPTURE_DEPTH,
            0,
            "capture",
            w,
            "32FC1",
            4,
            depth_m.iter().flat_map(|d| d.to_le_bytes()).collect(),
        )?;
        self.image(
            topics::CAPTURE_MASK,
            0,
            "capture",
            w,
            "mono8",
            1,
            mask.iter().map(|&m| if m { 255 } else { 0 }).collect(),
        )?;
        let json = serde_json::to_vec(answer).map_err(|e| RecordError::invalid(&self.part, e.to_string()))?;
        self.raw(topics::CAPTURE_ANSWER, 0, &json)
    }

    /// Completed steps.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Writes the summary and footer and gives the file its name.
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        self.writer.finish().map_err(|e| RecordError::invalid(&self.part, format!("cannot finish MCAP: {e}")))?;
        match self.writer.into_inner() {
            Sink::File(f) => {
                f.into_inner()
                    .map_err(|e| RecordError::Io { path: self.part.clone(), reason: e.into_error() })?
                    .sync_all()
                    .map_err(RecordError::io(&self.part))?;
                fs::rename(&self.part, &self.path).map_err(RecordError::io(&self.path))?;
            }
            Sink::Memory(_) => {
                return Err(RecordError::invalid(&self.path, "an archive in memory: use finish_bytes".to_string()));
            }
        }
        Ok(self.path)
    }

    /// Writes the summary and footer of an archive made `in_memory`: the
    /// file's bytes.
    pub fn finish_bytes(mut self) -> Result<Vec<u8>, RecordError> {
        self.writer.finish().map_err(|e| RecordError::invalid(&self.part, format!("cannot finish MCAP: {e}")))?;
        match self.writer.into_inner() {
            Sink::Memory(m) => Ok(m.into_inner()),
            Sink::File(_) => Err(RecordError::invalid(&self.path, "an archive on disk: use finish".to_string())),
        }
    }
}

/// `foldsformer act`'s decision as a one-step archive at `path`: the
/// network's view as observation 0 with the heatmaps and the action (no
/// view after it: nothing was executed), and the real capture on the
/// `/capture/...` topics.
#[allow(clippy::too_many_arguments)]
pub fn write_act(
    path: &Path,
    run: &RunInfo,
    intrinsics: &foldsformer_sim::Intrinsics,
    depth_m: &[f32],
    mask: &[bool],
    view: &foldsformer_lab::Rectified,
    decision: &foldsformer_lab::Decision,
    answer: &foldsformer_lab::CaptureAnswer,
) -> Result<PathBuf, RecordError> {
    let mut archive = EpisodeArchive::create(path, run, &view.camera)?;
    let frame = Frame::from_depth(view.camera.width_px, view.depth_m.clone(), view.mask.clone(), view.camera.height_m);
    archive.observation(0, 0.0, &frame, &[])?;
    let (pick, place) = (answer.pick.table_m, answer.place.table_m);
    let action = ActionRecord {
        step: answer.step.saturating_sub(1),
        pick_px: decision.pick_px,
        place_px: decision.place_px,
        action: PickPlace::new(
            nalgebra::Vector2::new(pick[0] as f32, pick[1] as f32),
            nalgebra::Vector2::new(place[0] as f32, place[1] as f32),
        ),
        grasped: None,
    };
    let d = &decision.diagnostics;
    archive.action(0.0, &action, [d.pick_heatmap.as_deref(), d.place_heatmap.as_deref()], &[])?;
    let answer_json = serde_json::to_value(answer).map_err(|e| RecordError::invalid(path, e.to_string()))?;
    archive.capture(intrinsics, depth_m, mask, &answer_json)?;
    archive.end_step(
        0,
        0.0,
        serde_json::json!({ "preprocess_ms": answer.preprocess_ms, "policy_ms": answer.policy_ms }),
    )?;
    archive.finish()
}
