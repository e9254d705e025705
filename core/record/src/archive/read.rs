//! Reading an episode archive back, and summarising any MCAP file.

use std::collections::BTreeMap;
use std::path::Path;

use foxglove::Decode;
use foxglove::messages::{CameraCalibration, PointCloud, RawImage};
use nalgebra::Vector3;

use super::write::{ActionRecord, RunInfo};
use super::{RUN_METADATA, topics};
use crate::error::RecordError;

/// One observation read back.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArchivedObservation {
    /// Simulated time (s).
    pub t_s: f64,
    /// Depth (m), exactly as written.
    pub depth_m: Vec<f32>,
    /// Cloth mask.
    pub mask: Vec<bool>,
    /// Shaded colour image.
    pub rgb: Vec<u8>,
    /// Particle positions (m), exactly as written.
    pub positions: Vec<Vector3<f32>>,
    /// The solver's state beyond the positions (`SolverState::to_bytes`),
    /// where the archive has it (archives written before it existed do not).
    pub solver_state: Option<Vec<u8>>,
}

/// An episode read back: its completed steps.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchivedEpisode {
    /// The run's configuration.
    pub run: RunInfo,
    /// Image width and height (px).
    pub width_px: u32,
    /// Observations 0 ..= steps.
    pub observations: Vec<ArchivedObservation>,
    /// The completed steps' actions.
    pub actions: Vec<ActionRecord>,
    /// The completed steps' metrics.
    pub metrics: Vec<serde_json::Value>,
    /// The pick and place heatmaps of each completed step, if any.
    pub heatmaps: Vec<[Option<Heatmap>; 2]>,
    /// The attention maps of each completed step, as archived (empty where
    /// the policy captured none): name, side (px) and values.
    pub attention: Vec<Vec<AttentionMap>>,
    /// The real capture the view was made from (`foldsformer act`'s
    /// archives): then `observations` holds the view each step was chosen
    /// on, with no view after the last (nothing was executed).
    pub capture: Option<ArchivedCapture>,
    /// `None` for a whole file; otherwise why it ends early (it was cut, or
    /// its writer stopped): the steps above are the ones before the break.
    pub truncated: Option<String>,
}

/// `act`'s capture, as archived.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchivedCapture {
    /// Columns (px).
    pub width_px: u32,
    /// Rows (px).
    pub height_px: u32,
    /// The capture's camera matrix K, row-major (px).
    pub k: [f64; 9],
    /// z-depth (m); 0 where there is no reading.
    pub depth_m: Vec<f32>,
    /// The cloth mask.
    pub mask: Vec<bool>,
    /// `act`'s answer (`foldsformer_lab::CaptureAnswer` as JSON).
    pub answer: serde_json::Value,
}

/// A heatmap as archived: its side (px) and mono8 values (probability x 255).
pub type Heatmap = (u32, Vec<u8>);

/// An attention map as archived: its name (the image's `frame_id`), side
/// (px) and values.
pub type AttentionMap = (String, u32, Vec<f32>);

/// What an MCAP file holds, for `foldsformer inspect`.
#[derive(Debug, Clone, PartialEq)]
pub struct Inspection {
    /// Per topic: schema name, message encoding, message count.
    pub channels: BTreeMap<String, (String, String, u64)>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// First and last log time (ns).
    pub time_range_ns: Option<(u64, u64)>,
    /// Why the file ends early, if it does.
    pub truncated: Option<String>,
}

/// Every record of `bytes` (chunks decompressed), in file order, as far as
/// they read; the error, if the file breaks off.
fn records(bytes: &[u8], mut each: impl FnMut(mcap::records::Record<'_>) -> Result<(), String>) -> Option<String> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Some("not an MCAP file (it does not start with the MCAP magic bytes)".into());
    }
    let reader = match mcap::read::ChunkFlattener::new(bytes) {
        Ok(r) => r,
        Err(e) => return Some(format!("not an MCAP file ({e})")),
    };
    let mut footer = false;
    for rec in reader {
        match rec {
            Ok(mcap::records::Record::Footer(_)) => footer = true,
            Ok(r) => {
                if let Err(why) = each(r) {
                    return Some(why);
                }
            }
            Err(e) => return Some(format!("the file breaks off ({e})")),
        }
    }
    (!footer).then(|| "the file has no footer: its writer stopped before finishing it".to_string())
}

/// Summarises any MCAP file.
pub fn inspect(path: &Path) -> Result<Inspection, RecordError> {
    let bytes = std::fs::read(path).map_err(RecordError::io(path))?;
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut chans: BTreeMap<u16, String> = BTreeMap::new();
    let mut out =
        Inspection { channels: BTreeMap::new(), metadata: BTreeMap::new(), time_range_ns: None, truncated: None };
    let broke = records(&bytes, |r| {
        match r {
            mcap::records::Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name);
            }
            mcap::records::Record::Channel(c) => {
                let schema = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                out.channels.entry(c.topic.clone()).or_insert((schema, c.message_encoding.clone(), 0));
                chans.insert(c.id, c.topic);
            }
            mcap::records::Record::Message { header, .. } => {
                if let Some(e) = chans.get(&header.channel_id).and_then(|t| out.channels.get_mut(t)) {
                    e.2 += 1;
                }
                let t = header.log_time;
                out.time_range_ns = Some(out.time_range_ns.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
            }
            mcap::records::Record::Metadata(m) => {
                out.metadata.insert(m.name, m.metadata);
            }
            _ => {}
        }
        Ok(())
    });
    if let Some(why) = broke.as_ref().filter(|_| out.channels.is_empty() && out.metadata.is_empty()) {
        return Err(RecordError::invalid(path, why.clone()));
    }
    out.truncated = broke;
    Ok(out)
}

fn f32s(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// Reads an episode archive written by `EpisodeArchive`: its completed
/// steps, bit-identical depth and particles. A file that breaks off gives
/// the steps before the break (`truncated` says why); a file that is not
/// an episode archive is an error naming it.
pub fn read_archive(path: &Path) -> Result<ArchivedEpisode, RecordError> {
    let bytes = crate::files::read(path).map_err(RecordError::io(path))?;
    read_archive_bytes(&bytes, path)
}

/// `read_archive` of a file's bytes; `path` names it in errors.
pub fn read_archive_bytes(bytes: &[u8], path: &Path) -> Result<ArchivedEpisode, RecordError> {
    let mut chans: BTreeMap<u16, String> = BTreeMap::new();
    let mut run: Option<RunInfo> = None;
    let mut width_px = 0u32;
    // Observations and per-step records, as they arrive.
    let mut obs: Vec<ArchivedObservation> = Vec::new();
    let mut partial = ArchivedObservation::default();
    let mut actions = Vec::new();
    let mut metrics = Vec::new();
    let mut heatmaps: Vec<[Option<Heatmap>; 2]> = Vec::new();
    let mut current_heat: [Option<Heatmap>; 2] = [None, None];
    let mut attention: Vec<Vec<AttentionMap>> = Vec::new();
    let mut current_attention: Vec<AttentionMap> = Vec::new();
    let mut capture: Option<ArchivedCapture> = None;
    let broke = records(&bytes, |r| {
        match r {
            mcap::records::Record::Channel(c) => {
                chans.insert(c.id, c.topic);
            }
            mcap::records::Record::Metadata(m) if m.name == RUN_METADATA => run = Some(RunInfo::from_map(m.metadata)),
            mcap::records::Record::Message { header, data } => {
                let topic = chans.get(&header.channel_id).map(String::as_str).unwrap_or("");
                let t_s = header.log_time as f64 * 1e-9;
                let image =
                    |d: &[u8]| RawImage::decode(d).map_err(|e| format!("a {topic} message does not decode: {e}"));
                match topic {
                    topics::CALIBRATION => {}
                    topics::CAPTURE_CALIBRATION
                    | topics::CAPTURE_DEPTH
                    | topics::CAPTURE_MASK
                    | topics::CAPTURE_ANSWER => {
                        let c = capture.get_or_insert_with(|| ArchivedCapture {
                            width_px: 0,
                            height_px: 0,
                            k: [0.0; 9],
                            depth_m: Vec::new(),
                            mask: Vec::new(),
                            answer: serde_json::Value::Null,
                        });
                        match topic {
                            topics::CAPTURE_CALIBRATION => {
                                let cal = CameraCalibration::decode(&data[..])
                                    .map_err(|e| format!("the capture's calibration does not decode: {e}"))?;
                                c.k = cal
                                    .k
                                    .get(..9)
                                    .and_then(|k| k.try_into().ok())
                                    .ok_or("the capture's K is not 3 x 3")?;
                            }
                            topics::CAPTURE_DEPTH => {
                                let img = image(&data)?;
                                let depth_m = f32s(&img.data);
                                if img.encoding != "32FC1" || depth_m.len() != img.width as usize * img.height as usize
                                {
                                    return Err(format!(
                                        "the capture's depth is {} values of {} for {} x {} pixels (expected 32FC1, one a pixel)",
                                        depth_m.len(),
                                        img.encoding,
                                        img.width,
                                        img.height
                                    ));
                                }
                                (c.width_px, c.height_px, c.depth_m) = (img.width, img.height, depth_m);
                            }
                            topics::CAPTURE_MASK => c.mask = image(&data)?.data.iter().map(|&b| b > 127).collect(),
                            _ => {
                                c.answer = serde_json::from_slice(&data)
                                    .map_err(|e| format!("the capture's answer is not valid JSON: {e}"))?;
                            }
                        }
                    }
                    topics::DEPTH => {
                        let img = image(&data)?;
                        if img.encoding != "32FC1" {
                            return Err(format!("depth encoded as {}, expected 32FC1", img.encoding));
                        }
                        width_px = img.width;
                        partial.t_s = t_s;
                        partial.depth_m = f32s(&img.data);
                    }
                    topics::SOLVER_STATE => partial.solver_state = Some(data.to_vec()),
                    topics::MASK => partial.mask = image(&data)?.data.iter().map(|&b| b > 127).collect(),
                    topics::RGB => partial.rgb = image(&data)?.data.to_vec(),
                    topics::PARTICLES => {
                        let cloud =
                            PointCloud::decode(&data[..]).map_err(|e| format!("a point cloud does not decode: {e}"))?;
                        if cloud.point_stride != 12 {
                            return Err(format!("point stride {}, expected 12 (float32 x y z)", cloud.point_stride));
                        }
                        partial.positions =
                            f32s(&cloud.data).chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect();
                        let complete = partial.depth_m.len() == (width_px * width_px) as usize
                            && partial.mask.len() == partial.depth_m.len();
                        if !complete {
                            return Err("an observation lacks its depth or mask image".into());
                        }
                        obs.push(std::mem::take(&mut partial));
                    }
                    topics::ACTIONS => actions.push(
                        serde_json::from_slice::<ActionRecord>(&data)
                            .map_err(|e| format!("an action is not valid JSON: {e}"))?,
                    ),
                    topics::PICK_HEATMAP | topics::PLACE_HEATMAP => {
                        let img = image(&data)?;
                        current_heat[usize::from(topic == topics::PLACE_HEATMAP)] =
                            Some((img.width, img.data.to_vec()));
                    }
                    topics::ATTENTION => {
                        let img = image(&data)?;
                        if img.encoding != "32FC1" {
                            return Err(format!("an attention map encoded as {}, expected 32FC1", img.encoding));
                        }
                        current_attention.push((img.frame_id.clone(), img.width, f32s(&img.data)));
                    }
                    topics::METRICS => {
                        let v: serde_json::Value =
                            serde_json::from_slice(&data).map_err(|e| format!("metrics are not valid JSON: {e}"))?;
                        metrics.push(v.get("metrics").cloned().unwrap_or(serde_json::Value::Null));
                        heatmaps.push(std::mem::take(&mut current_heat));
                        attention.push(std::mem::take(&mut current_attention));
                    }
                    _ => {}
                }
            }
            _ => {}
        }
        Ok(())
    });
    if let Some(c) = &capture
        && (c.depth_m.is_empty() || c.mask.len() != c.depth_m.len())
    {
        return Err(RecordError::invalid(
            path,
            format!(
                "the capture's mask has {} pixels, its depth {}: the archive is damaged",
                c.mask.len(),
                c.depth_m.len()
            ),
        ));
    }
    let run = match run {
        Some(r) => r,
        None => {
            return Err(RecordError::invalid(
                path,
                broke.unwrap_or_else(|| "no foldsformer.run metadata: not an episode archive of this program".into()),
            ));
        }
    };
    // Only completed steps: step k needs its action, its metrics and observation k + 1
    // (a capture's archive: observation k, the view it was chosen on).
    let after = usize::from(capture.is_none());
    let steps = metrics.len().min(actions.len()).min(obs.len().saturating_sub(after));
    let cut = steps < metrics.len() || steps < actions.len() || obs.len() > steps + after;
    if obs.is_empty() {
        return Err(RecordError::invalid(path, broke.unwrap_or_else(|| "the archive holds no observation".into())));
    }
    obs.truncate(steps + after);
    actions.truncate(steps);
    metrics.truncate(steps);
    heatmaps.truncate(steps);
    attention.truncate(steps);
    let truncated = match broke {
        Some(why) => Some(why),
        None if cut => Some("the last step is incomplete".into()),
        None => None,
    };
    Ok(ArchivedEpisode { run, width_px, observations: obs, actions, metrics, heatmaps, attention, capture, truncated })
}
