//! Training checkpoints on disk: a run folder holding
//! - `train.toml`: the configuration, as run;
//! - `checkpoint.json`: the run's state (`TrainState`: step, epoch, data
//!   order, every loss, the network), written last, atomically;
//! - `step-NNNNNNNN.weights.safetensors`: the weights at that step;
//! - `step-NNNNNNNN.optimizer.safetensors`: Adam's moments (not needed to
//!   run the policy, only to resume).
//!
//! The state names its step, so a kill between writes leaves the previous
//! complete checkpoint in force; older step files are deleted once the new
//! state is written. A shipped checkpoint needs `checkpoint.json` and its
//! weights file only.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

use candle_core::Tensor;
use foldsformer_policy::Foldsformer;
use foldsformer_policy::train::average::{Ingredient, average_weights};
use foldsformer_policy::train::checkpoint::{AveragedFrom, fnv1a, from_safetensors, model_from, to_safetensors};
use foldsformer_policy::train::{TrainConfig, TrainState, Trainer};

use crate::dataset::write_atomically;
use crate::error::RecordError;

/// The state file of a run folder.
pub const STATE_FILE: &str = "checkpoint.json";
/// The configuration file of a run folder.
pub const CONFIG_FILE: &str = "train.toml";

/// The weights file of step `step`.
pub fn weights_file(step: u64) -> String {
    format!("step-{step:08}.weights.safetensors")
}

/// The optimiser file of step `step`.
pub fn optimizer_file(step: u64) -> String {
    format!("step-{step:08}.optimizer.safetensors")
}

/// Writes the trainer's checkpoint into `dir` (created if missing).
pub fn write_checkpoint(dir: &Path, trainer: &Trainer) -> Result<(), RecordError> {
    fs::create_dir_all(dir).map_err(RecordError::io(dir))?;
    let bad = |e: foldsformer_policy::PolicyError| RecordError::invalid(dir, e.to_string());
    let weights = trainer.weights_bytes().map_err(bad)?;
    let optimizer = trainer.optimizer_bytes().map_err(bad)?;
    let state = trainer.state_for(&weights);
    write_atomically(&dir.join(weights_file(state.step)), &weights)?;
    write_atomically(&dir.join(optimizer_file(state.step)), &optimizer)?;
    write_atomically(&dir.join(CONFIG_FILE), state.config.to_toml().as_bytes())?;
    let json = serde_json::to_vec_pretty(&state).map_err(|e| RecordError::invalid(dir, e.to_string()))?;
    write_atomically(&dir.join(STATE_FILE), &json)?;
    // Older steps are superseded.
    let keep = [weights_file(state.step), optimizer_file(state.step)];
    if let Ok(entries) = fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("step-") && name.ends_with(".safetensors") && !keep.contains(&name) {
                let _ = fs::remove_file(e.path());
            }
        }
    }
    Ok(())
}

/// A checkpoint read back.
#[derive(Debug, Clone)]
pub struct CheckpointFiles {
    /// The run folder.
    pub dir: PathBuf,
    /// The state.
    pub state: TrainState,
    /// The weights.
    pub weights: HashMap<String, Tensor>,
}

/// `path` is a run folder or its `checkpoint.json`: the folder.
fn run_dir(path: &Path) -> PathBuf {
    if crate::files::is_dir(path) {
        path.to_path_buf()
    } else {
        path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    }
}

/// A run's losses, as `plot loss` draws them.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct TrainingRecord {
    /// Always `foldsformer-checkpoint` (`checkpoint::FORMAT`).
    pub format: String,
    /// Every step's loss.
    pub history: Vec<foldsformer_policy::train::StepRecord>,
    /// Every finished epoch.
    pub epochs: Vec<foldsformer_policy::train::EpochRecord>,
    /// The checkpoints averaged, for averaged weights (which have no losses of their own).
    #[serde(default)]
    pub averaged_from: Vec<AveragedFrom>,
}

/// Reads the losses of a run: a run folder (its `checkpoint.json`), or a
/// state file kept without its weights or sample order (a training record,
/// such as `demos/model/pretrain-record.json`). The weights are not read.
pub fn read_training_record(path: &Path) -> Result<TrainingRecord, RecordError> {
    let file = if crate::files::is_dir(path) { path.join(STATE_FILE) } else { path.to_path_buf() };
    if !crate::files::exists(&file) {
        let what = if file == path { "no such file".to_string() } else { format!("no {STATE_FILE} here") };
        return Err(RecordError::invalid(
            path,
            format!("{what}: give a run folder of `foldsformer train` or a training record (.json)"),
        ));
    }
    let text = crate::files::read(&file).map_err(RecordError::io(&file))?;
    let record: TrainingRecord = serde_json::from_slice(&text).map_err(|e| {
        RecordError::invalid(&file, format!("not a training record ({e}); was it written by `foldsformer train`?"))
    })?;
    if record.format != foldsformer_policy::train::checkpoint::FORMAT {
        return Err(RecordError::invalid(
            &file,
            format!(
                "format \"{}\", not {}: not a training record",
                record.format,
                foldsformer_policy::train::checkpoint::FORMAT
            ),
        ));
    }
    if !record.averaged_from.is_empty() {
        let sources: Vec<&str> = record.averaged_from.iter().map(|a| a.checkpoint.as_str()).collect();
        return Err(RecordError::invalid(
            &file,
            format!(
                "averaged weights (`foldsformer average`) have no losses of their own: plot the runs averaged, {}",
                sources.join(", ")
            ),
        ));
    }
    Ok(record)
}

/// Reads the state and weights of the checkpoint at `path` (a run folder
/// or its `checkpoint.json`), checking the weights against the state's
/// digest and network.
pub fn read_checkpoint(path: &Path) -> Result<CheckpointFiles, RecordError> {
    let dir = run_dir(path);
    let state_path = dir.join(STATE_FILE);
    if !crate::files::exists(&state_path) {
        return Err(RecordError::invalid(
            path,
            format!("no {STATE_FILE} here: a checkpoint is a run folder written by `foldsformer train`"),
        ));
    }
    let text = crate::files::read(&state_path).map_err(RecordError::io(&state_path))?;
    let state: TrainState = serde_json::from_slice(&text).map_err(|e| {
        RecordError::invalid(
            &state_path,
            format!("not a Foldsformer checkpoint state ({e}); was it written by `foldsformer train`?"),
        )
    })?;
    let wpath = dir.join(weights_file(state.step));
    let bytes = crate::files::read(&wpath).map_err(RecordError::io(&wpath))?;
    if fnv1a(&[&bytes]) != state.weights_digest {
        return Err(RecordError::invalid(
            &wpath,
            format!("does not match the digest in {STATE_FILE}: the file is damaged or from another run"),
        ));
    }
    let origin = wpath.display().to_string();
    let weights = from_safetensors(&bytes, &origin).map_err(|e| RecordError::invalid(&wpath, e.to_string()))?;
    foldsformer_policy::train::checkpoint::check_weights(&state.network, &weights, &origin)
        .map_err(|e| RecordError::invalid(&wpath, e.to_string()))?;
    Ok(CheckpointFiles { dir, state, weights })
}

/// The optimiser moments of a checkpoint (for `--resume`).
pub fn read_moments(ckpt: &CheckpointFiles) -> Result<HashMap<String, Tensor>, RecordError> {
    if !ckpt.state.averaged_from.is_empty() {
        return Err(RecordError::invalid(
            ckpt.dir.join(STATE_FILE),
            "averaged weights (`foldsformer average`) have no optimiser state to resume: start a new run from them with --init",
        ));
    }
    let p = ckpt.dir.join(optimizer_file(ckpt.state.step));
    let bytes = fs::read(&p).map_err(RecordError::io(&p))?;
    from_safetensors(&bytes, &p.display().to_string()).map_err(|e| RecordError::invalid(&p, e.to_string()))
}

/// The network of a checkpoint, ready for inference.
pub fn load_model(path: &Path) -> Result<(Foldsformer, CheckpointFiles), RecordError> {
    let ckpt = read_checkpoint(path)?;
    let model = model_from(&ckpt.state.network, &ckpt.weights, &path.display().to_string())
        .map_err(|e| RecordError::invalid(path, e.to_string()))?;
    Ok((model, ckpt))
}

/// Writes into the new run folder `out` the weighted mean of the
/// checkpoints `sources` (run folders, each with its share; see
/// `foldsformer_policy::train::average`). They must be of one network.
/// The folder holds `checkpoint.json`, `train.toml` and the weights, like a
/// trained run, so every command that reads a checkpoint reads it. Its
/// state is the first source's configuration and data, with no losses of
/// its own, marked complete, and lists the sources in `averaged_from`.
/// `out` must not hold a checkpoint yet: nothing is overwritten.
pub fn write_average(out: &Path, sources: &[(PathBuf, f64)]) -> Result<TrainState, RecordError> {
    if crate::files::exists(&out.join(STATE_FILE)) {
        return Err(RecordError::invalid(
            out,
            format!("already holds a checkpoint ({STATE_FILE}): choose a new folder for --out"),
        ));
    }
    let read: Vec<CheckpointFiles> = sources.iter().map(|(p, _)| read_checkpoint(p)).collect::<Result<_, _>>()?;
    let Some(first) = read.first() else {
        return Err(RecordError::invalid(out, "no checkpoints to average: name each with --checkpoint"));
    };
    for (c, (p, _)) in read.iter().zip(sources).skip(1) {
        if let Some(why) = network_difference(&c.state.network, &first.state.network) {
            return Err(RecordError::invalid(
                p,
                format!(
                    "another network than {}: {why}; only checkpoints of one network can be averaged",
                    sources[0].0.display()
                ),
            ));
        }
    }
    let names: Vec<String> = sources.iter().map(|(p, _)| p.display().to_string()).collect();
    let ingredients: Vec<Ingredient<'_>> = read
        .iter()
        .zip(sources)
        .zip(&names)
        .map(|((c, (_, share)), name)| Ingredient { weights: &c.weights, share: *share, origin: name })
        .collect();
    let bad = |e: foldsformer_policy::PolicyError| RecordError::invalid(out, e.to_string());
    let (mean, shares) = average_weights(&first.state.network, &ingredients).map_err(bad)?;
    let bytes = to_safetensors(&mean).map_err(bad)?;
    let mut state = first.state.clone();
    state.init = None;
    state.epoch = state.config.epochs;
    state.batch_in_epoch = 0;
    state.step = 0;
    state.order = Vec::new();
    state.history = Vec::new();
    state.epochs = Vec::new();
    state.complete = true;
    state.seconds = 0.0;
    state.weights_digest = fnv1a(&[&bytes]);
    state.averaged_from = read
        .iter()
        .zip(&names)
        .zip(&shares)
        .map(|((c, name), share)| AveragedFrom {
            checkpoint: name.clone(),
            weights_digest: c.state.weights_digest.clone(),
            share: *share,
        })
        .collect();
    fs::create_dir_all(out).map_err(RecordError::io(out))?;
    write_atomically(&out.join(weights_file(state.step)), &bytes)?;
    write_atomically(&out.join(CONFIG_FILE), state.config.to_toml().as_bytes())?;
    let json = serde_json::to_vec_pretty(&state).map_err(|e| RecordError::invalid(out, e.to_string()))?;
    // Last, so that a folder without it holds no checkpoint.
    write_atomically(&out.join(STATE_FILE), &json)?;
    Ok(state)
}

/// The first field in which network `a` differs from `b`, as "FIELD A
/// here, B there"; `None` when they are the same network.
fn network_difference(
    a: &foldsformer_policy::FoldsformerConfig,
    b: &foldsformer_policy::FoldsformerConfig,
) -> Option<String> {
    if a == b {
        return None;
    }
    let (va, vb) = (serde_json::to_value(a).ok()?, serde_json::to_value(b).ok()?);
    let (Some(ma), Some(mb)) = (va.as_object(), vb.as_object()) else {
        return Some("the networks differ".into());
    };
    ma.iter()
        .find(|(k, v)| mb.get(*k) != Some(*v))
        .map(|(k, v)| format!("{k} {v} here, {} there", mb.get(k).map_or("none".to_string(), ToString::to_string)))
        .or_else(|| Some("the networks differ".into()))
}

/// Reads a training configuration file.
pub fn read_train_config(path: &Path) -> Result<TrainConfig, RecordError> {
    let text = fs::read_to_string(path).map_err(RecordError::io(path))?;
    TrainConfig::from_toml(&text, &path.display().to_string()).map_err(|e| RecordError::invalid(path, e.to_string()))
}
