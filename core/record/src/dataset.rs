//! Datasets on disk: a folder of episode archives `episode-NNNNNN.mcap`
//! (MCAP, the `archive` format: exact float depth, masks, shaded views,
//! particles, actions; metadata `foldsformer.run` with `command =
//! datagen` and the episode's index, kind and plan) and one manifest per
//! shard, `manifest-shard-I-of-N.json` (format version 2).
//!
//! Version 1 datasets (`episode-NNNNNN.fsep`: `FSEPISO1`, a u32 length and
//! a JSON header, 16-bit depth PNGs in 0.1 mm units, then f32 particle
//! triples) are still read, never written.
//!
//! Writing is resumable and safe to kill: each episode is written to a
//! `.tmp` file and renamed when complete, so a rerun skips the episodes
//! that exist and redoes a partial one; the manifest is written last. A run
//! split with `--shard I/N` makes the episodes whose index is I modulo N;
//! putting the shards' folders together (copying their files into one)
//! gives the whole dataset, since file names carry the global index and
//! every episode depends only on the seed and its index.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;

use foldsformer_lab::datagen::{Trajectory, TrajectoryAction};
use foldsformer_sim::{Camera, ClothSpec, Frame, Task};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::archive::{ActionRecord, EpisodeArchive, RunInfo, read_archive};
use crate::error::RecordError;

const MAGIC: &[u8; 8] = b"FSEPISO1";

/// The JSON header of an episode file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeHeader {
    /// Its index in the dataset.
    pub index: u64,
    /// The run's seed.
    pub seed: u64,
    /// How the run drew its episodes (the lab's plan, as JSON).
    pub plan: serde_json::Value,
    /// `random`, `expert` or `on-policy`.
    pub kind: String,
    /// The task, for expert and on-policy episodes.
    pub task: Option<Task>,
    /// The cloth.
    pub cloth: ClothSpec,
    /// Image width and height (px).
    pub width_px: u32,
    /// Depth PNG units per metre (version 1 files); 0 for archives, whose depth is exact.
    #[serde(default)]
    pub depth_png_units_per_m: f32,
    /// Particles.
    pub particles: usize,
    /// Observations (one more than actions).
    pub observations: usize,
    /// The actions.
    pub actions: Vec<TrajectoryAction>,
}

/// An episode read back.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeData {
    /// The header.
    pub header: EpisodeHeader,
    /// Depth observations (m), in 0.1 mm steps.
    pub depth_m: Vec<Vec<f32>>,
    /// Particle positions with each observation (m), exact.
    pub positions: Vec<Vec<Vector3<f32>>>,
}

/// The manifest of one shard of a dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always `foldsformer-dataset`.
    pub format: String,
    /// Format version.
    pub version: u32,
    /// `random`, `expert` or `on-policy`.
    pub kind: String,
    /// The task, for expert and on-policy datasets.
    pub task: Option<Task>,
    /// The run's seed.
    pub seed: u64,
    /// Episodes in the whole dataset (all shards).
    pub episodes_total: u64,
    /// This shard: [I, N].
    pub shard: [u64; 2],
    /// How the episodes were drawn (the lab's plan, as JSON).
    pub plan: serde_json::Value,
    /// This shard's episode files.
    pub episodes: Vec<String>,
    /// The program that wrote it.
    pub program_version: String,
}

/// The dataset format version this program writes.
pub const DATASET_VERSION: u32 = 2;

/// The file name of episode `index`.
pub fn episode_name(index: u64) -> String {
    format!("episode-{index:06}.mcap")
}

/// Writes trajectory `index` of a run as an episode archive at `path`.
pub fn write_episode(
    path: &Path,
    index: u64,
    seed: u64,
    plan: &serde_json::Value,
    traj: &Trajectory,
) -> Result<(), RecordError> {
    let kind = match (&traj.on_policy, traj.task) {
        (Some(_), _) => "on-policy",
        (None, Some(_)) => "expert",
        (None, None) => "random",
    };
    let bad = |why: String| RecordError::invalid(path, why);
    let run = RunInfo {
        command: "datagen".into(),
        task: traj.task.map(|t| t.name().to_string()),
        cloth: serde_json::to_string(&traj.cloth).map_err(|e| bad(e.to_string()))?,
        seed,
        policy: match (&traj.on_policy, traj.task) {
            (Some(run), _) => run.policy.clone(),
            (None, Some(_)) => "demonstrator".into(),
            (None, None) => "random".into(),
        },
        checkpoint: None,
        program_version: env!("CARGO_PKG_VERSION").into(),
        extra: [
            ("index".to_string(), index.to_string()),
            ("kind".to_string(), kind.to_string()),
            ("plan".to_string(), plan.to_string()),
        ]
        .into(),
    };
    let camera = Camera::new(traj.width_px).map_err(|e| bad(e.to_string()))?;
    let n = traj.depth_m.len();
    let executed_ok = traj.on_policy.as_ref().is_none_or(|run| run.executed.len() == traj.actions.len());
    if traj.masks.len() != n
        || traj.rgb.len() != n
        || traj.positions.len() != n
        || traj.actions.len() + 1 != n
        || !executed_ok
    {
        return Err(bad("a trajectory whose observations, masks, images, states and actions do not line up".into()));
    }
    let mut a = EpisodeArchive::create(path, &run, &camera)?;
    let frame = |k: usize| Frame {
        width_px: traj.width_px,
        depth_m: traj.depth_m[k].clone(),
        mask: traj.masks[k].clone(),
        grey: Vec::new(),
        rgb: traj.rgb[k].clone(),
    };
    // Observation k at k seconds: trajectories do not keep simulated time.
    a.observation(0, 0.0, &frame(0), &traj.positions[0])?;
    for (k, act) in traj.actions.iter().enumerate() {
        let rec = ActionRecord {
            step: k,
            pick_px: act.pick_px,
            place_px: act.place_px,
            action: act.action,
            grasped: act.grasped,
        };
        a.action(k as f64, &rec, [None, None], &[])?;
        a.observation(k + 1, (k + 1) as f64, &frame(k + 1), &traj.positions[k + 1])?;
        // An on-policy step also keeps what the policy executed (`actions` are the labels).
        let executed = traj.on_policy.as_ref().and_then(|run| run.executed.get(k));
        let metrics = match executed {
            Some(done) => serde_json::json!({ "executed": done }),
            None => serde_json::json!({}),
        };
        a.end_step(k, (k + 1) as f64, metrics)?;
    }
    a.finish().map(|_| ())
}

/// Reads an episode archive of a dataset.
fn read_episode_archive(path: &Path) -> Result<EpisodeData, RecordError> {
    let a = read_archive(path)?;
    let bad = |why: String| {
        RecordError::invalid(path, format!("{why}: not a complete dataset episode; delete it to have it made again"))
    };
    if let Some(why) = &a.truncated {
        return Err(bad(why.clone()));
    }
    if a.run.command != "datagen" {
        return Err(bad(format!("an archive of `{}`", a.run.command)));
    }
    let get = |k: &str| a.run.extra.get(k).cloned().ok_or_else(|| bad(format!("no {k} in its metadata")));
    let index: u64 = get("index")?.parse().map_err(|_| bad("a bad index".into()))?;
    let plan: serde_json::Value = serde_json::from_str(&get("plan")?).map_err(|e| bad(format!("a bad plan: {e}")))?;
    let task = match &a.run.task {
        Some(t) => Some(t.parse::<Task>().map_err(|e| bad(e.to_string()))?),
        None => None,
    };
    let cloth: ClothSpec = serde_json::from_str(&a.run.cloth).map_err(|e| bad(format!("a bad cloth: {e}")))?;
    let header = EpisodeHeader {
        index,
        seed: a.run.seed,
        plan,
        kind: get("kind")?,
        task,
        cloth,
        width_px: a.width_px,
        depth_png_units_per_m: 0.0,
        particles: a.observations.first().map_or(0, |o| o.positions.len()),
        observations: a.observations.len(),
        actions: a
            .actions
            .iter()
            .map(|r| TrajectoryAction {
                pick_px: r.pick_px,
                place_px: r.place_px,
                action: r.action,
                grasped: r.grasped,
            })
            .collect(),
    };
    let (depth_m, positions) = a.observations.into_iter().map(|o| (o.depth_m, o.positions)).unzip();
    Ok(EpisodeData { header, depth_m, positions })
}

/// Reads the header of an episode file, and returns it with the bytes and
/// the offset where the frames start.
fn read_header(path: &Path) -> Result<(EpisodeHeader, Vec<u8>, usize), RecordError> {
    let bytes = fs::read(path).map_err(RecordError::io(path))?;
    let bad = |why: &str| {
        RecordError::invalid(path, format!("{why}: not a complete episode file; delete it to have it made again"))
    };
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(bad("wrong magic"));
    }
    let len = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    let json = bytes.get(12..12 + len).ok_or_else(|| bad("truncated header"))?;
    let header: EpisodeHeader =
        serde_json::from_slice(json).map_err(|e| RecordError::invalid(path, format!("bad header: {e}")))?;
    if !(header.depth_png_units_per_m > 0.0) || header.width_px == 0 || header.width_px > 4096 {
        return Err(bad("bad image size or depth units"));
    }
    Ok((header, bytes, 12 + len))
}

/// Reads an episode file: an archive, or a version 1 `.fsep` file.
pub fn read_episode(path: &Path) -> Result<EpisodeData, RecordError> {
    if path.extension().is_some_and(|e| e == "mcap") {
        return read_episode_archive(path);
    }
    let (header, bytes, mut at) = read_header(path)?;
    let bad = |why: &str| RecordError::invalid(path, format!("{why}: not a complete episode file"));
    // Every count is bounded by the bytes that are there before anything is allocated.
    let state_bytes = header.particles.checked_mul(12).ok_or_else(|| bad("particle count too large"))?;
    let positions_bytes =
        state_bytes.checked_mul(header.observations).ok_or_else(|| bad("observation count too large"))?;
    if positions_bytes > bytes.len() || header.observations > bytes.len() {
        return Err(bad("truncated"));
    }
    let mut take = |n: usize| -> Result<&[u8], RecordError> {
        let end = at.checked_add(n).ok_or_else(|| bad("truncated"))?;
        let s = bytes.get(at..end).ok_or_else(|| bad("truncated"))?;
        at = end;
        Ok(s)
    };
    let u32_at = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
    let mut depth_m = Vec::with_capacity(header.observations);
    for _ in 0..header.observations {
        let len = u32_at(take(4)?);
        let img =
            image::load_from_memory(take(len)?).map_err(|e| RecordError::invalid(path, e.to_string()))?.to_luma16();
        if img.dimensions() != (header.width_px, header.width_px) {
            return Err(bad("a depth frame of the wrong size"));
        }
        depth_m.push(img.as_raw().iter().map(|&u| u as f32 / header.depth_png_units_per_m).collect());
    }
    let mut positions = Vec::with_capacity(header.observations);
    for _ in 0..header.observations {
        let raw = take(state_bytes)?;
        let f = |k: usize| f32::from_le_bytes([raw[k], raw[k + 1], raw[k + 2], raw[k + 3]]);
        positions.push((0..header.particles).map(|i| Vector3::new(f(12 * i), f(12 * i + 4), f(12 * i + 8))).collect());
    }
    if at != bytes.len() {
        return Err(bad("trailing bytes"));
    }
    Ok(EpisodeData { header, depth_m, positions })
}

/// A shard of a dataset run: which episodes, where.
#[derive(Debug, Clone)]
pub struct ShardRun<'a> {
    /// The output folder.
    pub dir: &'a Path,
    /// Episodes in the whole dataset.
    pub total: u64,
    /// This shard, I of N (0-based I).
    pub shard: (u64, u64),
    /// Worker threads.
    pub threads: usize,
}

/// Parses `I/N` (0 <= I < N).
pub fn parse_shard(text: &str) -> Result<(u64, u64), String> {
    let err = || format!("--shard {text:?}: write I/N with 0 <= I < N, for example 0/4");
    let (i, n) = text.split_once('/').ok_or_else(err)?;
    let (i, n): (u64, u64) = (i.trim().parse().map_err(|_| err())?, n.trim().parse().map_err(|_| err())?);
    if n == 0 || i >= n {
        return Err(err());
    }
    Ok((i, n))
}

/// Makes this shard's missing episodes with `make(index)`, in parallel,
/// then writes the shard's manifest. Returns how many episodes it made
/// (the others existed). `on_done` hears of each finished episode.
pub fn run_shard(
    run: &ShardRun<'_>,
    manifest: Manifest,
    make: &(dyn Fn(u64) -> Result<Trajectory, String> + Sync),
    on_done: &(dyn Fn(u64, usize, usize) + Sync),
) -> Result<usize, RecordError> {
    let dir = run.dir;
    fs::create_dir_all(dir).map_err(RecordError::io(dir))?;
    let probe = dir.join(".write-test");
    fs::write(&probe, b"").map_err(RecordError::io(dir))?;
    let _ = fs::remove_file(&probe);
    let (i, n) = run.shard;
    check_same_run(dir, &manifest)?;
    let mine: Vec<u64> = (0..run.total).filter(|k| k % n == i).collect();
    let mut todo = Vec::new();
    for &k in &mine {
        let path = dir.join(episode_name(k));
        if !path.exists() {
            todo.push(k);
            continue;
        }
        // An episode already there must come from this very run.
        let h = read_episode_archive(&path)?.header;
        if h.index != k
            || h.seed != manifest.seed
            || h.plan != manifest.plan
            || h.kind != manifest.kind
            || h.task != manifest.task
        {
            return Err(RecordError::invalid(
                &path,
                format!(
                    "made by another run (seed {}, {} {:?}); this run is seed {} ({} {:?}): use a new --out folder, or the same settings to resume",
                    h.seed, h.kind, h.task, manifest.seed, manifest.kind, manifest.task
                ),
            ));
        }
    }
    // The episodes on a pool of `threads` workers; the first failure stops
    // the rest (the episodes written stay: a rerun keeps them).
    let done = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let failure: Mutex<Option<RecordError>> = Mutex::new(None);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(run.threads.max(1))
        .build()
        .map_err(|e| RecordError::invalid(dir, format!("cannot start {} worker threads: {e}", run.threads)))?;
    pool.install(|| {
        todo.par_iter().for_each(|&index| {
            if failed.load(Ordering::SeqCst) {
                return;
            }
            let path = dir.join(episode_name(index));
            let result = make(index)
                .map_err(|why| RecordError::invalid(&path, why))
                .and_then(|traj| write_episode(&path, index, manifest.seed, &manifest.plan, &traj));
            match result {
                Ok(()) => on_done(index, done.fetch_add(1, Ordering::SeqCst) + 1, todo.len()),
                Err(e) => {
                    failed.store(true, Ordering::SeqCst);
                    if let Ok(mut f) = failure.lock() {
                        f.get_or_insert(e);
                    }
                }
            }
        });
    });
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let manifest = Manifest { episodes: mine.iter().map(|&k| episode_name(k)).collect(), shard: [i, n], ..manifest };
    let json = serde_json::to_vec_pretty(&manifest).map_err(|e| RecordError::invalid(dir, e.to_string()))?;
    write_atomically(&dir.join(format!("manifest-shard-{i}-of-{n}.json")), &json)?;
    Ok(todo.len())
}

/// Refuses a folder whose shard manifests describe another run.
fn check_same_run(dir: &Path, manifest: &Manifest) -> Result<(), RecordError> {
    for (path, m) in read_manifests(dir)? {
        if m.version != manifest.version {
            return Err(RecordError::invalid(
                path,
                format!(
                    "a dataset of format version {} (this program writes version {}): use a new --out folder",
                    m.version, manifest.version
                ),
            ));
        }
        let same = m.format == manifest.format
            && m.kind == manifest.kind
            && m.task == manifest.task
            && m.seed == manifest.seed
            && m.episodes_total == manifest.episodes_total
            && m.shard[1] == manifest.shard[1]
            && m.plan == manifest.plan;
        if !same {
            return Err(RecordError::invalid(
                path,
                "belongs to another run (kind, task, seed, episode count, shard count or plan differ): use a new --out folder",
            ));
        }
    }
    Ok(())
}

fn read_manifests(dir: &Path) -> Result<Vec<(PathBuf, Manifest)>, RecordError> {
    let mut out = Vec::new();
    for entry in fs::read_dir(dir).map_err(RecordError::io(dir))? {
        let entry = entry.map_err(RecordError::io(dir))?;
        let name = entry.file_name().to_string_lossy().to_string();
        if name.starts_with("manifest-shard-") && name.ends_with(".json") {
            let text = fs::read_to_string(entry.path()).map_err(RecordError::io(entry.path()))?;
            let m: Manifest =
                serde_json::from_str(&text).map_err(|e| RecordError::invalid(entry.path(), e.to_string()))?;
            out.push((entry.path(), m));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(out)
}

/// Writes `bytes` to `path` through `path.tmp` and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), RecordError> {
    let tmp = PathBuf::from(format!("{}.tmp", path.display()));
    let mut f = fs::File::create(&tmp).map_err(RecordError::io(&tmp))?;
    f.write_all(bytes).map_err(RecordError::io(&tmp))?;
    f.sync_all().map_err(RecordError::io(&tmp))?;
    fs::rename(&tmp, path).map_err(RecordError::io(path))
}

/// The episode files of a dataset folder, sorted: every shard of one run
/// must be there, each with its manifest.
pub fn dataset_episodes(dir: &Path) -> Result<Vec<PathBuf>, RecordError> {
    let manifests = read_manifests(dir)?;
    let Some((_, first)) = manifests.first() else {
        return Err(RecordError::invalid(
            dir,
            "no manifest-shard-*.json: not a finished dataset (rerun its datagen command)",
        ));
    };
    let n = first.shard[1];
    let mut seen = vec![false; n as usize];
    let mut names = Vec::new();
    for (path, m) in &manifests {
        let same = m.kind == first.kind
            && m.task == first.task
            && m.seed == first.seed
            && m.episodes_total == first.episodes_total
            && m.shard[1] == n
            && m.plan == first.plan;
        if !same {
            return Err(RecordError::invalid(path, "belongs to another run than the folder's other manifests"));
        }
        if let Some(s) = seen.get_mut(m.shard[0] as usize) {
            *s = true;
        }
        names.extend(m.episodes.iter().cloned());
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(RecordError::invalid(
            dir,
            format!("shard {missing} of {n} is missing: put every shard's folder together"),
        ));
    }
    names.sort();
    names.dedup();
    Ok(names.into_iter().map(|n| dir.join(n)).collect())
}
