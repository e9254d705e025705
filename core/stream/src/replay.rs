//! Replaying an episode archive into a recording: the same entities as the
//! live stream, less the motion between steps (archives hold the states
//! between actions) and the expert's colouring (archives do not hold the
//! expert).

use foldsformer_record::archive::ArchivedEpisode;
use foldsformer_sim::{Camera, Cloth, ClothSpec, SimConfig};

use crate::episode::{ActionView, EpisodeLog, StreamConfig};
use crate::error::StreamError;

/// Logs `episode` into `rec`. The camera is the reference camera at the
/// archive's width; the cloth's mesh is rebuilt from its configuration
/// (without it, particles only).
pub fn replay(rec: rerun::RecordingStream, episode: &ArchivedEpisode, title: &str) -> Result<(), StreamError> {
    let camera = Camera::new(episode.width_px)
        .map_err(|e| StreamError::Rerun { what: "the archive's camera".into(), why: e.to_string() })?;
    let sim = SimConfig::default();
    let cloth = serde_json::from_str::<ClothSpec>(&episode.run.cloth)
        .ok()
        .and_then(|spec| Cloth::new(&spec, sim.rest_height_m, sim.total_mass_kg).ok());
    let (triangles, spacing_m) = match &cloth {
        Some(c) if c.len() == episode.observations.first().map_or(0, |o| o.positions.len()) => {
            (c.triangles().to_vec(), c.spec().spacing_m)
        }
        _ => (Vec::new(), ClothSpec::square(2).spacing_m),
    };
    let mut log =
        EpisodeLog::new(rec, camera, triangles, spacing_m, StreamConfig { motion_fps: 0.0, ..Default::default() });
    log.begin(title)?;
    for (k, o) in episode.observations.iter().enumerate() {
        if k > 0 {
            let (prev, a) = (&episode.observations[k - 1], &episode.actions[k - 1]);
            let maps: Vec<Option<Vec<f32>>> = episode
                .heatmaps
                .get(k - 1)
                .map(|h| {
                    h.iter()
                        .map(|m| m.as_ref().map(|(_, v)| v.iter().map(|&b| f32::from(b) / 255.0).collect()))
                        .collect()
                })
                .unwrap_or_default();
            let view = ActionView {
                pick_px: a.pick_px,
                place_px: a.place_px,
                pick_m: a.action.pick_m,
                place_m: a.action.place_m,
                grasped: a.grasped,
                observation_depth_m: &prev.depth_m,
                heatmaps: [maps.first().and_then(|m| m.as_deref()), maps.get(1).and_then(|m| m.as_deref())],
                attention: &[],
            };
            log.action(k - 1, prev.t_s, &view)?;
        }
        log.observation(k, o.t_s, &o.depth_m, &o.positions)?;
        if k > 0 {
            if let Some(m) = episode.metrics.get(k - 1).and_then(|m| m.as_object()) {
                for (name, v) in m {
                    if let Some(x) = v.as_f64() {
                        let (name, x) = match name.as_str() {
                            "max_height_m" => ("max_height_mm".to_string(), x * 1000.0),
                            n => (n.to_string(), x),
                        };
                        log.metric(k, o.t_s, &name, x)?;
                    }
                }
            }
        }
    }
    if let Some(why) = &episode.truncated {
        log.text(
            episode.observations.len().saturating_sub(1),
            episode.observations.last().map_or(0.0, |o| o.t_s),
            rerun::TextLogLevel::WARN,
            &format!("the archive ends early: {why}"),
        )?;
    }
    log.recording().flush_blocking().map_err(|e| StreamError::Rerun { what: "flushing".into(), why: e.to_string() })
}
