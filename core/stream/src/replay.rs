//! Replaying what was written to disk into a recording: an episode archive,
//! or a dataset trajectory as `datagen` makes it. The same entities as the
//! live stream, less the motion between steps (files hold the states
//! between actions) and the expert's colouring (files do not hold the
//! expert).

use foldsformer_lab::datagen::Trajectory;
use foldsformer_record::archive::ArchivedEpisode;
use foldsformer_sim::{Camera, Cloth, ClothSpec, PickPlace, SimConfig};
use nalgebra::Vector3;

use crate::episode::{ActionView, EpisodeLog, StreamConfig};
use crate::error::StreamError;

/// An observation as read back: simulated time (NaN: unknown), depth (m),
/// particle positions (m).
type Obs<'a> = (f64, &'a [f32], &'a [Vector3<f32>]);

/// One step as read back: the action, its heatmaps, its metrics.
struct Step<'a> {
    view: ActionView<'a>,
    metrics: Vec<(String, f64)>,
}

impl<'a> Step<'a> {
    /// Step `k` of what was recorded, before observation `k` (`observations[k].1`).
    fn new(
        a: (&[f32; 2], &[f32; 2], &PickPlace, Option<usize>),
        observation_depth_m: &'a [f32],
        heatmaps: [Option<&'a [f32]>; 2],
        metrics: Vec<(String, f64)>,
    ) -> Self {
        let (pick_px, place_px, action, grasped) = a;
        Self {
            view: ActionView {
                pick_px: *pick_px,
                place_px: *place_px,
                pick_m: action.pick_m,
                place_m: action.place_m,
                grasped,
                observation_depth_m,
                heatmaps,
                attention: &[],
            },
            metrics,
        }
    }
}

/// Logs observations (time, depth, particles) with the steps between them.
fn log_states<'a>(
    rec: rerun::RecordingStream,
    prefix: &str,
    width_px: u32,
    cloth_json: &str,
    title: &str,
    observations: &[Obs<'a>],
    steps: &[Step<'a>],
) -> Result<EpisodeLog, StreamError> {
    let camera = Camera::new(width_px)
        .map_err(|e| StreamError::Rerun { what: "the recorded camera".into(), why: e.to_string() })?;
    let sim = SimConfig::default();
    let cloth = serde_json::from_str::<ClothSpec>(cloth_json)
        .ok()
        .and_then(|spec| Cloth::new(&spec, sim.rest_height_m, sim.total_mass_kg).ok());
    let (triangles, spacing_m) = match &cloth {
        Some(c) if c.len() == observations.first().map_or(0, |o| o.2.len()) => {
            (c.triangles().to_vec(), c.spec().spacing_m)
        }
        _ => (Vec::new(), ClothSpec::square(2).spacing_m),
    };
    let mut log =
        EpisodeLog::new(rec, camera, triangles, spacing_m, StreamConfig { motion_fps: 0.0, ..Default::default() })
            .with_prefix(prefix);
    log.begin(title)?;
    for (k, &(t_s, depth, positions)) in observations.iter().enumerate() {
        if let Some(step) = k.checked_sub(1).and_then(|j| steps.get(j)) {
            log.action(k - 1, observations[k - 1].0, &step.view)?;
        }
        log.observation(k, t_s, depth, positions)?;
        if let Some(step) = k.checked_sub(1).and_then(|j| steps.get(j)) {
            for (name, x) in &step.metrics {
                log.metric(k, t_s, name, *x)?;
            }
        }
    }
    Ok(log)
}

fn flushed(log: EpisodeLog) -> Result<(), StreamError> {
    log.recording().flush_blocking().map_err(|e| StreamError::Rerun { what: "flushing".into(), why: e.to_string() })
}

/// Logs `episode` into `rec`. The camera is the reference camera at the
/// archive's width; the cloth's mesh is rebuilt from its configuration
/// (without it, particles only).
pub fn replay(rec: rerun::RecordingStream, episode: &ArchivedEpisode, title: &str) -> Result<(), StreamError> {
    flushed(replay_under(rec, "", episode, title)?)
}

/// Two episodes of one configuration in one recording, under `A/` and
/// `B/`, on the one step timeline: observation k of both at step k.
pub fn replay_pair(
    rec: rerun::RecordingStream,
    a: &ArchivedEpisode,
    b: &ArchivedEpisode,
    title: &str,
) -> Result<(), StreamError> {
    let log = replay_under(rec.clone(), "A", a, &format!("{title}; A: {}", a.run.policy))?;
    drop(log);
    flushed(replay_under(rec, "B", b, &format!("{title}; B: {}", b.run.policy))?)
}

fn replay_under(
    rec: rerun::RecordingStream,
    prefix: &str,
    episode: &ArchivedEpisode,
    title: &str,
) -> Result<EpisodeLog, StreamError> {
    let heatmaps: Vec<[Option<Vec<f32>>; 2]> = episode
        .heatmaps
        .iter()
        .map(|h| h.clone().map(|m| m.map(|(_, v)| v.iter().map(|&b| f32::from(b) / 255.0).collect())))
        .collect();
    let observations: Vec<Obs<'_>> =
        episode.observations.iter().map(|o| (o.t_s, o.depth_m.as_slice(), o.positions.as_slice())).collect();
    let steps: Vec<Step<'_>> = episode
        .actions
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let metrics = episode
                .metrics
                .get(k)
                .and_then(|m| m.as_object())
                .map(|m| {
                    m.iter()
                        .filter_map(|(name, v)| {
                            let x = v.as_f64()?;
                            Some(match name.as_str() {
                                "max_height_m" => ("max_height_mm".to_string(), x * 1000.0),
                                n => (n.to_string(), x),
                            })
                        })
                        .collect()
                })
                .unwrap_or_default();
            Step::new(
                (&a.pick_px, &a.place_px, &a.action, a.grasped),
                observations.get(k).map_or(&[], |o| o.1),
                heatmaps.get(k).map_or([None, None], |h| [h[0].as_deref(), h[1].as_deref()]),
                metrics,
            )
        })
        .collect();
    let log = log_states(rec, prefix, episode.width_px, &episode.run.cloth, title, &observations, &steps)?;
    if let Some(why) = &episode.truncated {
        log.text(
            episode.observations.len().saturating_sub(1),
            episode.observations.last().map_or(0.0, |o| o.t_s),
            rerun::TextLogLevel::WARN,
            &format!("the archive ends early: {why}"),
        )?;
    }
    Ok(log)
}

/// Logs a dataset trajectory into `rec` on the `step` timeline (datasets
/// keep no simulated times).
pub fn trajectory(rec: rerun::RecordingStream, t: &Trajectory, title: &str) -> Result<(), StreamError> {
    let observations: Vec<Obs<'_>> =
        t.depth_m.iter().zip(&t.positions).map(|(d, p)| (f64::NAN, d.as_slice(), p.as_slice())).collect();
    let steps: Vec<Step<'_>> =
        t.actions
            .iter()
            .enumerate()
            .map(|(k, a)| {
                let metrics = t.masks.get(k + 1).map_or(Vec::new(), |m| {
                    vec![("mask_area_px".to_string(), m.iter().filter(|&&x| x).count() as f64)]
                });
                Step::new(
                    (&a.pick_px, &a.place_px, &a.action, a.grasped),
                    observations.get(k).map_or(&[], |o| o.1),
                    [None, None],
                    metrics,
                )
            })
            .collect();
    let cloth = serde_json::to_string(&t.cloth).unwrap_or_default();
    flushed(log_states(rec, "", t.width_px, &cloth, title, &observations, &steps)?)
}
