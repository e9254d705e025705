//! What a checkpoint holds, as bytes: the weights and the optimiser moments
//! as safetensors, and the run's state as JSON. Writing them to files is
//! the record crate's work; this module makes and checks the contents.

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use crate::config::FoldsformerConfig;
use crate::error::{Context, PolicyError};
use crate::init::param_specs;
use crate::model::Foldsformer;
use crate::train::config::TrainConfig;

/// The state file's `format`.
pub const FORMAT: &str = "foldsformer-checkpoint";
/// The state file's version.
pub const VERSION: u32 = 1;

/// What the run trained on, to refuse resuming on other data.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataFingerprint {
    /// Trajectories.
    pub trajectories: usize,
    /// Training samples.
    pub train_samples: usize,
    /// Validation samples.
    pub val_samples: usize,
    /// FNV-1a 64 of every frame and label, hex.
    pub digest: String,
    /// Where the data came from (dataset folders), for people.
    pub sources: Vec<String>,
}

/// The mean loss of one optimiser step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Optimiser step (1-based).
    pub step: u64,
    /// Epoch (0-based).
    pub epoch: usize,
    /// Pick + place BCE.
    pub loss: f32,
}

/// One finished epoch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// Epoch (0-based).
    pub epoch: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f32,
    /// Validation loss (no augmentation); `None` without validation data.
    pub val_loss: Option<f32>,
    /// Wall time of the epoch (s).
    pub seconds: f64,
}

/// A run's state: enough, with the weights and moments, to continue exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Always `foldsformer-checkpoint`.
    pub format: String,
    /// Format version.
    pub version: u32,
    /// The run's configuration.
    pub config: TrainConfig,
    /// The network it resolves to.
    pub network: FoldsformerConfig,
    /// The data.
    pub data: DataFingerprint,
    /// What the weights started from (`--init`), if not the seed.
    pub init: Option<String>,
    /// The epoch in progress (0-based); `config.epochs` when complete.
    pub epoch: usize,
    /// Batches of `epoch` already taken.
    pub batch_in_epoch: usize,
    /// Optimiser steps taken.
    pub step: u64,
    /// The order of the training samples in `epoch` (indices into the training samples).
    pub order: Vec<u32>,
    /// Every step's loss.
    pub history: Vec<StepRecord>,
    /// Every finished epoch.
    pub epochs: Vec<EpochRecord>,
    /// True once every epoch is done.
    pub complete: bool,
    /// Training time so far (s).
    pub seconds: f64,
    /// FNV-1a 64 of the weights file, hex (the checkpoint's identity).
    pub weights_digest: String,
    /// For weights averaged from other checkpoints (`foldsformer average`):
    /// those checkpoints and their shares. Empty for a trained run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub averaged_from: Vec<AveragedFrom>,
}

/// One checkpoint in an average, as the averaged state records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AveragedFrom {
    /// The checkpoint, as it was named.
    pub checkpoint: String,
    /// Its weights' digest (`weights_digest`).
    pub weights_digest: String,
    /// Its share of the mean (the shares sum to 1).
    pub share: f64,
}

/// FNV-1a 64, fed piece by piece.
#[derive(Debug, Clone, Copy)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Adds bytes.
    pub fn update(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The digest as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// FNV-1a 64 over byte slices, as 16 hex digits.
pub fn fnv1a(parts: &[&[u8]]) -> String {
    let mut h = Fnv1a::default();
    for p in parts {
        h.update(p);
    }
    h.hex()
}

/// Named tensors as safetensors bytes (names sorted, so the bytes are reproducible).
pub fn to_safetensors(tensors: &HashMap<String, Tensor>) -> Result<Vec<u8>, PolicyError> {
    let mut named: Vec<(&String, &Tensor)> = tensors.iter().collect();
    named.sort_by(|a, b| a.0.cmp(b.0));
    safetensors::tensor::serialize(named.into_iter().map(|(k, v)| (k.as_str(), v)), None)
        .map_err(|e| PolicyError::Input(format!("cannot encode the tensors: {e}")))
}

/// Safetensors bytes back to named tensors; `origin` (a file) goes into the error.
pub fn from_safetensors(bytes: &[u8], origin: &str) -> Result<HashMap<String, Tensor>, PolicyError> {
    candle_core::safetensors::load_buffer(bytes, &Device::Cpu)
        .map_err(|e| PolicyError::Input(format!("{origin} is not a readable safetensors file: {e}")))
}

/// The weights of `varmap` as named tensors.
pub fn varmap_tensors(varmap: &VarMap) -> Result<HashMap<String, Tensor>, PolicyError> {
    let data = varmap.data().lock().map_err(|_| PolicyError::Input("the parameter map is poisoned".into()))?;
    Ok(data.iter().map(|(k, v)| (k.clone(), v.as_tensor().clone())).collect())
}

/// Checks that `weights` hold exactly the parameters of `cfg` with their
/// shapes; the error names the first mismatch and says what it means.
pub fn check_weights(
    cfg: &FoldsformerConfig,
    weights: &HashMap<String, Tensor>,
    origin: &str,
) -> Result<(), PolicyError> {
    for (name, shape, _) in param_specs(cfg) {
        let t = weights.get(&name).ok_or_else(|| {
            PolicyError::Input(format!(
                "{origin} has no tensor {name}: it was written for another network variant or preset than {:?}",
                cfg.variant
            ))
        })?;
        if t.dims() != shape.as_slice() {
            return Err(PolicyError::Input(format!(
                "{origin}: tensor {name} has shape {:?}, the configured network ({} px, D {}) needs {shape:?}: the checkpoint is of another preset",
                t.dims(),
                cfg.img_px,
                cfg.dim
            )));
        }
        if t.dtype() != DType::F32 {
            return Err(PolicyError::Input(format!("{origin}: tensor {name} is {:?}, expected f32", t.dtype())));
        }
    }
    Ok(())
}

/// A VarMap holding `weights` (checked against `cfg`).
pub fn varmap_from(
    cfg: &FoldsformerConfig,
    weights: &HashMap<String, Tensor>,
    origin: &str,
) -> Result<VarMap, PolicyError> {
    check_weights(cfg, weights, origin)?;
    let varmap = VarMap::new();
    {
        let mut data = varmap.data().lock().map_err(|_| PolicyError::Input("the parameter map is poisoned".into()))?;
        for (name, _, _) in param_specs(cfg) {
            let t = &weights[&name];
            data.insert(name.clone(), Var::from_tensor(t).ctx(&name)?);
        }
    }
    Ok(varmap)
}

/// Overwrites the values of `varmap` with `weights` (checked against `cfg`;
/// copied onto the device of `varmap`).
pub fn load_into(
    varmap: &VarMap,
    cfg: &FoldsformerConfig,
    weights: &HashMap<String, Tensor>,
    origin: &str,
) -> Result<(), PolicyError> {
    check_weights(cfg, weights, origin)?;
    let data = varmap.data().lock().map_err(|_| PolicyError::Input("the parameter map is poisoned".into()))?;
    for (name, var) in data.iter() {
        let t = weights.get(name).ok_or_else(|| PolicyError::Input(format!("{origin} has no tensor {name}")))?;
        var.set(&t.to_device(var.device()).ctx(name)?).ctx(name)?;
    }
    Ok(())
}

/// A network built on `weights`, for inference.
pub fn model_from(
    cfg: &FoldsformerConfig,
    weights: &HashMap<String, Tensor>,
    origin: &str,
) -> Result<Foldsformer, PolicyError> {
    let varmap = varmap_from(cfg, weights, origin)?;
    Foldsformer::new(cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu))
}
