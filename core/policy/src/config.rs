//! `FoldsformerConfig`: the network's shape, with the paper's preset and
//! our CPU preset.

use serde::{Deserialize, Serialize};

use crate::error::PolicyError;

/// Which network: the paper's full model or one of its ablations (SPEC section 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Space attention, time self-attention over the sub-goals, time
    /// cross-attention from the observation, MLP.
    Full,
    /// Space attention and MLP only.
    NoTimeAttn,
    /// The observation with one sub-goal at a time (2 frames).
    GoalConditioned,
}

/// The network's shape. Every field can be overridden.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoldsformerConfig {
    /// Input image width and height (px).
    pub img_px: usize,
    /// Patch width and height (px).
    pub patch_px: usize,
    /// Frames: the observation then the sub-goals (6; 2 for goal-conditioned).
    pub frames: usize,
    /// Token width D.
    pub dim: usize,
    /// Encoder blocks.
    pub blocks: usize,
    /// Attention heads (head width D / heads).
    pub heads: usize,
    /// MLP hidden width.
    pub mlp_hidden: usize,
    /// Decoder widths after the first 1x1 convolutions, one per bilinear x2
    /// upsampling (log2(patch_px) of them: four for patch 16); a last
    /// convolution gives 1 channel.
    pub decoder_channels: Vec<usize>,
    /// LayerNorm epsilon.
    pub ln_eps: f64,
    /// Full model or ablation.
    pub variant: Variant,
}

impl FoldsformerConfig {
    /// The paper's network: 224 px, patch 16, D 256, 8 blocks, 16 heads, MLP
    /// 1024, 6 frames, decoder 512-256-256-128-128-1: 11,656,194 parameters.
    pub fn paper() -> Self {
        Self {
            img_px: 224,
            patch_px: 16,
            frames: 6,
            dim: 256,
            blocks: 8,
            heads: 16,
            mlp_hidden: 1024,
            decoder_channels: vec![256, 256, 128, 128],
            ln_eps: 1e-5,
            variant: Variant::Full,
        }
    }

    /// The CPU preset: 112 px (half resolution), patch 16 (7 x 7 patches),
    /// D 128, 4 blocks, 8 heads, MLP 512. Provisional: the figures that
    /// justify it (training speed on this machine) come with the trainer.
    pub fn cpu() -> Self {
        Self {
            img_px: 112,
            patch_px: 16,
            frames: 6,
            dim: 128,
            blocks: 4,
            heads: 8,
            mlp_hidden: 512,
            decoder_channels: vec![128, 128, 64, 64],
            ln_eps: 1e-5,
            variant: Variant::Full,
        }
    }

    /// The same shape with another variant (goal-conditioned takes 2 frames).
    pub fn with_variant(mut self, variant: Variant) -> Self {
        self.variant = variant;
        self.frames = if variant == Variant::GoalConditioned { 2 } else { 6 };
        self
    }

    /// Patches per image side.
    pub fn grid(&self) -> usize {
        self.img_px / self.patch_px
    }

    /// Upsampling stages of the decoder: log2(patch_px).
    pub fn decoder_stages(&self) -> usize {
        self.patch_px.trailing_zeros() as usize
    }

    /// Patches per frame.
    pub fn patches(&self) -> usize {
        self.grid() * self.grid()
    }

    /// Width of one attention head.
    pub fn head_dim(&self) -> usize {
        self.dim / self.heads
    }

    /// Checks the fields against each other.
    pub fn validate(&self) -> Result<(), PolicyError> {
        let bad =
            |field: &'static str, value: String, why: &str| Err(PolicyError::Config { field, value, why: why.into() });
        if self.patch_px == 0 || self.img_px == 0 || !self.img_px.is_multiple_of(self.patch_px) {
            return bad("img_px", self.img_px.to_string(), "must be a positive multiple of patch_px");
        }
        if self.heads == 0 || !self.dim.is_multiple_of(self.heads) {
            return bad("heads", self.heads.to_string(), "must divide dim");
        }
        let min_frames = if self.variant == Variant::GoalConditioned { 2 } else { 3 };
        if self.frames < min_frames {
            return bad(
                "frames",
                self.frames.to_string(),
                "needs the observation and the sub-goals (6; 2 for goal-conditioned)",
            );
        }
        if !self.patch_px.is_power_of_two() || self.patch_px < 2 {
            return bad(
                "patch_px",
                self.patch_px.to_string(),
                "a power of two of at least 2: the decoder upsamples by 2 per stage back to the image",
            );
        }
        let stages = self.decoder_stages();
        if self.decoder_channels.len() != stages || self.decoder_channels.contains(&0) {
            return bad(
                "decoder_channels",
                format!("{:?}", self.decoder_channels),
                &format!("{stages} positive widths, one per x2 upsampling (log2 of patch_px {})", self.patch_px),
            );
        }
        if self.dim == 0
            || self.blocks == 0
            || self.mlp_hidden == 0
            || self.ln_eps.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return bad("dim", self.dim.to_string(), "dim, blocks, mlp_hidden and ln_eps must be positive");
        }
        Ok(())
    }
}
