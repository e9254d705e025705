//! `TrainConfig`: everything a training run needs besides its data, read
//! from TOML and written next to every checkpoint.
//!
//! ```toml
//! seed = 0            # weights, split, data order and augmentation
//! epochs = 10
//! batch = 8
//! threads = 2         # matrix-product threads (0: all cores)
//! checkpoint_every = 200   # optimiser steps between checkpoints
//!
//! [model]             # a preset, then any field of FoldsformerConfig
//! preset = "cpu"      # cpu | paper
//! variant = "full"    # full | no-time-attn | goal-conditioned
//!
//! [optimizer]         # Adam, no weight decay
//! lr = 1e-4
//!
//! [data]
//! val_fraction = 0.1       # of the trajectories, not of the samples
//! sigma_px_at_224 = 5.0    # target Gaussian, scaled to the resolution
//! rotate_deg = 5           # observation rotated by an integer in [-5, 5] deg
//! shift_px_at_224 = 5      # and shifted by an integer in [-5, 5] px (at 224)
//! expert_demo = "same"     # same | other: whose frames are the sub-goals of an expert sample
//! ```

use serde::{Deserialize, Serialize};

use crate::config::{FoldsformerConfig, Variant};
use crate::error::PolicyError;

/// A named network preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// `FoldsformerConfig::cpu()`.
    Cpu,
    /// `FoldsformerConfig::paper()`.
    Paper,
}

impl Preset {
    /// The preset's network.
    pub fn config(self) -> FoldsformerConfig {
        match self {
            Preset::Cpu => FoldsformerConfig::cpu(),
            Preset::Paper => FoldsformerConfig::paper(),
        }
    }
}

/// The network: a preset with optional overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// The starting point. Default `cpu`.
    #[serde(default = "default_preset")]
    pub preset: Preset,
    /// Full model or ablation. Default `full`.
    #[serde(default = "default_variant")]
    pub variant: Variant,
    /// Overrides `img_px`.
    pub img_px: Option<usize>,
    /// Overrides `patch_px` (then `decoder_channels` needs log2(patch_px) widths).
    pub patch_px: Option<usize>,
    /// Overrides `dim`.
    pub dim: Option<usize>,
    /// Overrides `blocks`.
    pub blocks: Option<usize>,
    /// Overrides `heads`.
    pub heads: Option<usize>,
    /// Overrides `mlp_hidden`.
    pub mlp_hidden: Option<usize>,
    /// Overrides `decoder_channels`.
    pub decoder_channels: Option<Vec<usize>>,
}

fn default_preset() -> Preset {
    Preset::Cpu
}
fn default_variant() -> Variant {
    Variant::Full
}

impl Default for ModelSpec {
    fn default() -> Self {
        Self {
            preset: Preset::Cpu,
            variant: Variant::Full,
            img_px: None,
            patch_px: None,
            dim: None,
            blocks: None,
            heads: None,
            mlp_hidden: None,
            decoder_channels: None,
        }
    }
}

impl ModelSpec {
    /// The network this spec names, checked.
    pub fn resolve(&self) -> Result<FoldsformerConfig, PolicyError> {
        let mut c = self.preset.config().with_variant(self.variant);
        if let Some(v) = self.img_px {
            c.img_px = v;
        }
        if let Some(v) = self.patch_px {
            c.patch_px = v;
        }
        if let Some(v) = self.dim {
            c.dim = v;
        }
        if let Some(v) = self.blocks {
            c.blocks = v;
        }
        if let Some(v) = self.heads {
            c.heads = v;
        }
        if let Some(v) = self.mlp_hidden {
            c.mlp_hidden = v;
        }
        if let Some(v) = &self.decoder_channels {
            c.decoder_channels = v.clone();
        }
        c.validate()?;
        Ok(c)
    }
}

/// Adam's settings (no weight decay).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerConfig {
    /// Learning rate. Default 1e-4 (SPEC section 8).
    pub lr: f64,
    /// First-moment decay. Default 0.9.
    pub beta1: f64,
    /// Second-moment decay. Default 0.999.
    pub beta2: f64,
    /// Denominator guard. Default 1e-8.
    pub eps: f64,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self { lr: 1e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// Where an expert sample's sub-goal frames come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExpertDemo {
    /// The sample's own trajectory (the paper's windows).
    Same,
    /// Another trajectory of the same task, drawn per sample: the
    /// demonstration is on another cloth, as at test time.
    Other,
}

/// How samples are made from trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DataConfig {
    /// Fraction of the trajectories held out for validation. Default 0.1.
    pub val_fraction: f64,
    /// Target Gaussian's standard deviation (px at 224; scaled). Default 5.
    pub sigma_px_at_224: f64,
    /// Largest rotation of the observation (whole degrees). Default 5.
    pub rotate_deg: u32,
    /// Largest shift of the observation (px at 224; scaled and rounded). Default 5.
    pub shift_px_at_224: u32,
    /// Sub-goal frames of expert samples. Default `same`.
    pub expert_demo: ExpertDemo,
}

impl Default for DataConfig {
    fn default() -> Self {
        Self {
            val_fraction: 0.1,
            sigma_px_at_224: 5.0,
            rotate_deg: 5,
            shift_px_at_224: 5,
            expert_demo: ExpertDemo::Same,
        }
    }
}

/// A training run's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Seeds the initial weights, the split, the data order and the augmentation. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Passes over the training samples. Default 10.
    #[serde(default = "default_epochs")]
    pub epochs: usize,
    /// Samples per optimiser step. Default 8.
    #[serde(default = "default_batch")]
    pub batch: usize,
    /// Matrix-product threads; 0 uses every core. Default 2.
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// Optimiser steps between checkpoints (one is also written at the end
    /// of every epoch). Default 200.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
    /// The network.
    #[serde(default)]
    pub model: ModelSpec,
    /// Adam.
    #[serde(default)]
    pub optimizer: OptimizerConfig,
    /// Samples.
    #[serde(default)]
    pub data: DataConfig,
}

fn default_epochs() -> usize {
    10
}
fn default_batch() -> usize {
    8
}
fn default_threads() -> usize {
    2
}
fn default_checkpoint_every() -> usize {
    200
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            epochs: default_epochs(),
            batch: default_batch(),
            threads: default_threads(),
            checkpoint_every: default_checkpoint_every(),
            model: ModelSpec::default(),
            optimizer: OptimizerConfig::default(),
            data: DataConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Parses TOML text; `origin` (a file name) goes into the error.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, PolicyError> {
        let cfg: Self = toml::from_str(text).map_err(|e| PolicyError::Input(format!("{origin}: {e}")))?;
        cfg.validate().map_err(|e| PolicyError::Input(format!("{origin}: {e}")))?;
        Ok(cfg)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# cannot write the configuration as TOML: {e}\n"))
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), PolicyError> {
        let bad =
            |field: &'static str, value: String, why: &str| Err(PolicyError::Config { field, value, why: why.into() });
        self.model.resolve()?;
        if self.batch == 0 {
            return bad("batch", "0".into(), "at least 1 sample per step");
        }
        if self.epochs == 0 {
            return bad("epochs", "0".into(), "at least 1");
        }
        if self.checkpoint_every == 0 {
            return bad("checkpoint_every", "0".into(), "at least 1 step");
        }
        let o = &self.optimizer;
        if !(o.lr > 0.0 && o.lr.is_finite()) {
            return bad("optimizer.lr", o.lr.to_string(), "a positive number, for example 1e-4");
        }
        if !(0.0..1.0).contains(&o.beta1) || !(0.0..1.0).contains(&o.beta2) {
            return bad("optimizer.beta1", format!("{} / {}", o.beta1, o.beta2), "beta1 and beta2 in [0, 1)");
        }
        if o.eps.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return bad("optimizer.eps", o.eps.to_string(), "positive, for example 1e-8");
        }
        let d = &self.data;
        if !(0.0..1.0).contains(&d.val_fraction) {
            return bad("data.val_fraction", d.val_fraction.to_string(), "in [0, 1)");
        }
        if !(d.sigma_px_at_224 > 0.0 && d.sigma_px_at_224.is_finite()) {
            return bad("data.sigma_px_at_224", d.sigma_px_at_224.to_string(), "positive, for example 5");
        }
        if d.rotate_deg > 45 {
            return bad("data.rotate_deg", d.rotate_deg.to_string(), "at most 45 (the paper uses 5)");
        }
        Ok(())
    }

    /// The network this run trains.
    pub fn network(&self) -> Result<FoldsformerConfig, PolicyError> {
        self.model.resolve()
    }
}
