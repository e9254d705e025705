//! `Foldsformer`: the space-time attention network of SPEC section 7, with
//! the paper's semantics and the published code's layer conventions.
//!
//! Shapes: input `[B, F, H, W]` depth frames (frame 0 the observation, then
//! the sub-goals), preprocessed; output pick and place logits `[B, 1, H, W]`.

use candle_core::{D, Tensor};
use candle_nn::VarBuilder;

use crate::config::{FoldsformerConfig, Variant};
use crate::error::{Context, PolicyError};
use crate::layers::{CrossAttention, LayerNorm, Linear, Mlp, SelfAttention};
use crate::upsample::upsample2x;

/// One encoder block.
#[derive(Debug, Clone)]
struct Block {
    norm1: LayerNorm,
    attn: SelfAttention,
    time: Option<TimeLayers>,
    norm2: LayerNorm,
    mlp: Mlp,
}

#[derive(Debug, Clone)]
struct TimeLayers {
    temporal_norm1: LayerNorm,
    temporal_attn: SelfAttention,
    temporal_fc: Linear,
    fusion_attn: CrossAttention,
    fusion_norm: LayerNorm,
}

/// Attention weights of one block, captured on request.
#[derive(Debug, Clone)]
pub struct BlockAttention {
    /// Space attention `[B, F, heads, P, P]`: per frame, each patch over the
    /// frame's patches (frame 0 only, `[B, 1, heads, P, P]`, when the
    /// sub-goals' encoding dropped theirs: `GoalEncoding::drop_space_attention`).
    pub space: Tensor,
    /// Time self-attention `[B, P, heads, S, S]` over the S sub-goal tokens at each patch position.
    pub time: Option<Tensor>,
    /// Cross-attention `[B, P, heads, S]`: each observation patch over the S sub-goal frames.
    pub cross: Option<Tensor>,
}

/// Sub-goal frames run through the encoder (`Foldsformer::encode_goals`):
/// everything the observation's pass needs of them.
#[derive(Debug, Clone)]
pub struct GoalEncoding {
    /// The network that made it (`Foldsformer::id`).
    pub(crate) model: u64,
    batch: usize,
    /// Per block with time layers: the cross-attention's keys and values, in heads `[B * P, heads, S, D / heads]`.
    kv: Vec<Option<(Tensor, Tensor)>>,
    /// The last sub-goal's tokens after the final norm `[B, P, D]`.
    last: Tensor,
    /// Per block, when captured: space attention `[B, S, heads, P, P]`
    /// (unless dropped), time self-attention `[B, P, heads, S, S]`.
    attention: Option<Vec<(Option<Tensor>, Option<Tensor>)>>,
}

impl GoalEncoding {
    /// Whether the sub-goals' attention was kept (`capture`).
    pub fn has_attention(&self) -> bool {
        self.attention.is_some()
    }

    /// Forgets the sub-goals' own space attention (S x heads x P x P a
    /// block: most of a captured encoding), keeping the time self-attention;
    /// the observation's pass then captures the observation's space
    /// attention only (`BlockAttention::space` of one frame).
    pub fn drop_space_attention(&mut self) {
        for (space, _) in self.attention.iter_mut().flatten() {
            *space = None;
        }
    }
}

/// Identities of networks, for `GoalEncoding`s.
static NEXT_MODEL_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// What a forward pass returns.
#[derive(Debug, Clone)]
pub struct Output {
    /// Pick logits `[B, 1, H, W]`.
    pub pick_logits: Tensor,
    /// Place logits `[B, 1, H, W]`.
    pub place_logits: Tensor,
    /// The filtered encoder output `[B, 2D, g, g]`: observation tokens, then the last sub-goal's.
    pub features: Tensor,
    /// Per block, when asked for.
    pub attention: Option<Vec<BlockAttention>>,
}

/// A 1x1 convolution with PyTorch's `[out, in, 1, 1]` weight.
#[derive(Debug, Clone)]
struct Conv1x1 {
    weight: Tensor,
    bias: Tensor,
}

impl Conv1x1 {
    fn new(vb: VarBuilder, inp: usize, out: usize) -> Result<Self, PolicyError> {
        let weight = vb.get((out, inp, 1, 1), "weight").ctx(&format!("{} weight", vb.prefix()))?;
        Ok(Self {
            weight: weight.reshape((out, inp)).ctx("conv weight")?,
            bias: vb.get(out, "bias").ctx(&format!("{} bias", vb.prefix()))?.reshape((out, 1)).ctx("conv bias")?,
        })
    }

    /// x [B, C, h, w] -> [B, out, h, w].
    fn forward(&self, x: &Tensor) -> Result<Tensor, PolicyError> {
        let (b, c, h, w) = x.dims4().ctx("conv input")?;
        let y = self.weight.broadcast_matmul(&x.reshape((b, c, h * w)).ctx("conv")?).ctx("conv")?;
        let out = self.weight.dim(0).ctx("conv")?;
        y.broadcast_add(&self.bias).and_then(|y| y.reshape((b, out, h, w))).ctx("conv")
    }
}

#[derive(Debug, Clone)]
struct Decoder {
    convs: Vec<Conv1x1>,
}

impl Decoder {
    fn new(vb: VarBuilder, inp: usize, widths: &[usize]) -> Result<Self, PolicyError> {
        let mut convs = Vec::new();
        let mut c = inp;
        for (k, &w) in widths.iter().chain(std::iter::once(&1)).enumerate() {
            convs.push(Conv1x1::new(vb.pp(format!("net.{}", 2 * k)), c, w)?);
            c = w;
        }
        Ok(Self { convs })
    }

    /// The layer-by-layer decoder: 1x1 convolution, upsampling, ... (as the
    /// published code runs it; kept to check the folded form against).
    pub(crate) fn forward_layers(&self, x: &Tensor) -> Result<Tensor, PolicyError> {
        let mut y = x.clone();
        let last = self.convs.len() - 1;
        for (k, conv) in self.convs.iter().enumerate() {
            y = conv.forward(&y)?;
            if k < last {
                y = upsample2x(&y)?;
            }
        }
        Ok(y)
    }

    /// The same map, folded: the decoder has no activations, and a 1x1
    /// convolution (mixing channels) commutes with a bilinear upsampling
    /// (mixing pixels, weights summing to 1, so constants stay constant).
    /// So it is exactly one 2D -> 1 map at the token grid, then four
    /// upsamplings of a single channel. The folded weights are products of
    /// the layers' own, so gradients reach every layer.
    fn forward(&self, x: &Tensor) -> Result<Tensor, PolicyError> {
        let mut w = self.convs[0].weight.clone();
        let mut b = self.convs[0].bias.clone();
        for conv in &self.convs[1..] {
            b = conv.weight.matmul(&b).and_then(|v| v + &conv.bias).ctx("decoder fold")?;
            w = conv.weight.matmul(&w).ctx("decoder fold")?;
        }
        let mut y = Conv1x1 { weight: w, bias: b }.forward(x)?;
        for _ in 1..self.convs.len() {
            y = upsample2x(&y)?;
        }
        Ok(y)
    }
}

/// The network.
#[derive(Debug, Clone)]
pub struct Foldsformer {
    /// Tells this network's sub-goal encodings from another's (clones share it).
    id: u64,
    cfg: FoldsformerConfig,
    patch_weight_t: Tensor,
    patch_bias: Tensor,
    pos_embed: Tensor,
    time_embed: Tensor,
    blocks: Vec<Block>,
    norm: LayerNorm,
    pick: Decoder,
    place: Decoder,
}

impl Foldsformer {
    /// Builds the network from `vb` (tensor names as the published code's).
    pub fn new(cfg: &FoldsformerConfig, vb: VarBuilder) -> Result<Self, PolicyError> {
        cfg.validate()?;
        let (d, p, f, n) = (cfg.dim, cfg.patch_px, cfg.frames, cfg.patches());
        let patch = vb.pp("patch_embed");
        let w = patch.get((d, 1, p, p), "weight").ctx("patch_embed weight")?;
        let patch_weight_t = w.reshape((d, p * p)).and_then(|w| w.t()).ctx("patch_embed weight")?;
        let patch_bias = patch.get(d, "bias").ctx("patch_embed bias")?;
        let pos_embed = vb.get((1, n, d), "pos_embed").ctx("pos_embed")?;
        let time_embed = vb.get((1, f, d), "time_embed").ctx("time_embed")?;
        let mut blocks = Vec::with_capacity(cfg.blocks);
        for i in 0..cfg.blocks {
            let b = vb.pp(format!("blocks.{i}"));
            let time = if cfg.variant == Variant::NoTimeAttn {
                None
            } else {
                Some(TimeLayers {
                    temporal_norm1: LayerNorm::new(b.pp("temporal_norm1"), d, cfg.ln_eps)?,
                    temporal_attn: SelfAttention::new(b.pp("temporal_attn"), d, cfg.heads)?,
                    temporal_fc: Linear::new(b.pp("temporal_fc"), d, d, true)?,
                    fusion_attn: CrossAttention::new(b.pp("fusion_attn"), d, cfg.heads)?,
                    fusion_norm: LayerNorm::new(b.pp("fusion_norm"), d, cfg.ln_eps)?,
                })
            };
            blocks.push(Block {
                norm1: LayerNorm::new(b.pp("norm1"), d, cfg.ln_eps)?,
                attn: SelfAttention::new(b.pp("attn"), d, cfg.heads)?,
                time,
                norm2: LayerNorm::new(b.pp("norm2"), d, cfg.ln_eps)?,
                mlp: Mlp::new(b.pp("mlp"), d, cfg.mlp_hidden)?,
            });
        }
        Ok(Self {
            id: NEXT_MODEL_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            cfg: cfg.clone(),
            patch_weight_t,
            patch_bias,
            pos_embed,
            time_embed,
            blocks,
            norm: LayerNorm::new(vb.pp("norm"), d, cfg.ln_eps)?,
            pick: Decoder::new(vb.pp("decoder_pick"), 2 * d, &cfg.decoder_channels)?,
            place: Decoder::new(vb.pp("decoder_place"), 2 * d, &cfg.decoder_channels)?,
        })
    }

    /// This network's identity: its clones share it, other networks differ.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The configuration.
    pub fn config(&self) -> &FoldsformerConfig {
        &self.cfg
    }

    /// Both decoders run layer by layer, unfolded, on `features` [B, 2D, g, g]:
    /// pick and place logits. For checking the folded decoder.
    pub fn decode_layers(&self, features: &Tensor) -> Result<(Tensor, Tensor), PolicyError> {
        Ok((self.pick.forward_layers(features)?, self.place.forward_layers(features)?))
    }

    /// The forward pass; `capture` also returns every block's attention weights.
    ///
    /// The sub-goal frames never see the observation (space attention stays
    /// within a frame, time self-attention among the sub-goals, the MLP per
    /// token; only the observation's cross-attention reads them), so the pass
    /// is `encode_goals` of frames 1.. followed by `forward_encoded` of frame
    /// 0, and a caller whose demonstration stays the same may keep the
    /// encoding and run only the second half.
    pub fn forward(&self, x: &Tensor, capture: bool) -> Result<Output, PolicyError> {
        let cfg = &self.cfg;
        let (b, f, h, w) = x.dims4().ctx("input")?;
        if f != cfg.frames || h != cfg.img_px || w != cfg.img_px {
            return Err(PolicyError::Input(format!(
                "frames of shape [{b}, {f}, {h}, {w}], expected [B, {}, {px}, {px}]",
                cfg.frames,
                px = cfg.img_px
            )));
        }
        let goals = self.encode_goals(&x.narrow(1, 1, f - 1).ctx("input")?, capture)?;
        self.forward_encoded(&x.narrow(1, 0, 1).ctx("input")?, &goals, capture)
    }

    /// Patch, position and time embeddings of `x` [B, k, H, W], frames
    /// `first..first + k` of the input: tokens [B, k, P, D].
    fn embed(&self, x: &Tensor, first: usize) -> Result<Tensor, PolicyError> {
        let cfg = &self.cfg;
        let (b, k, _, _) = x.dims4().ctx("input")?;
        let (d, p, g, n) = (cfg.dim, cfg.patch_px, cfg.grid(), cfg.patches());
        // Patch (row, col) -> token row * g + col.
        let patches = x
            .reshape((b * k, g, p, g, p))
            .and_then(|t| t.permute((0, 1, 3, 2, 4)))
            .and_then(|t| t.contiguous())
            .and_then(|t| t.reshape((b * k * n, p * p)))
            .ctx("patches")?;
        patches
            .matmul(&self.patch_weight_t)
            .and_then(|t| t.broadcast_add(&self.patch_bias))
            .and_then(|t| t.reshape((b, k, n, d)))
            .and_then(|t| t.broadcast_add(&self.pos_embed.unsqueeze(0)?))
            .and_then(|t| t.broadcast_add(&self.time_embed.narrow(1, first, k)?.reshape((1, k, 1, d))?))
            .ctx("embeddings")
    }

    /// Runs the sub-goal frames `goals` [B, S, H, W] (S = frames - 1,
    /// preprocessed) through the encoder; `capture` keeps their attention.
    pub fn encode_goals(&self, goals: &Tensor, capture: bool) -> Result<GoalEncoding, PolicyError> {
        let cfg = &self.cfg;
        let (b, s, h, w) = goals.dims4().ctx("sub-goals")?;
        if s + 1 != cfg.frames || h != cfg.img_px || w != cfg.img_px {
            return Err(PolicyError::Input(format!(
                "sub-goal frames of shape [{b}, {s}, {h}, {w}], expected [B, {}, {px}, {px}]",
                cfg.frames - 1,
                px = cfg.img_px
            )));
        }
        let (d, n) = (cfg.dim, cfg.patches());
        let mut t = self.embed(goals, 1)?;
        let mut kv = Vec::with_capacity(self.blocks.len());
        let mut attention = Vec::new();
        let last_block = self.blocks.len() - 1;
        for (i, block) in self.blocks.iter().enumerate() {
            let op = |what: &str| format!("block {i} sub-goal {what}");
            // 1. Space attention within every frame.
            let xs = t.reshape((b * s, n, d)).ctx(&op("space"))?;
            let (a, space_w) = block.attn.forward(&block.norm1.forward(&xs)?)?;
            let xs = (xs + a).ctx(&op("space residual"))?;
            let mut time_w = None;
            t = match &block.time {
                None => {
                    kv.push(None);
                    xs.reshape((b, s, n, d)).ctx(&op("tokens"))?
                }
                Some(tl) => {
                    let per_patch = xs
                        .reshape((b, s, n, d))
                        .and_then(|t| t.permute((0, 2, 1, 3)))
                        .and_then(|t| t.contiguous())
                        .and_then(|t| t.reshape((b * n, s, d)))
                        .ctx(&op("time layout"))?;
                    // 2. Time self-attention over the sub-goals at each patch position.
                    let (a, tw) = tl.temporal_attn.forward(&tl.temporal_norm1.forward(&per_patch)?)?;
                    let goals = (per_patch + tl.temporal_fc.forward(&a)?).ctx(&op("time residual"))?;
                    // The keys and values of step 3, the observation's cross-attention.
                    kv.push(Some(tl.fusion_attn.keys_values(&goals)?));
                    if capture {
                        time_w = Some(tw.reshape((b, n, cfg.heads, s, s)).ctx(&op("capture"))?);
                    }
                    goals
                        .reshape((b, n, s, d))
                        .and_then(|t| t.permute((0, 2, 1, 3)))
                        .and_then(|t| t.contiguous())
                        .ctx(&op("tokens"))?
                }
            };
            if capture {
                let space = space_w.reshape((b, s, cfg.heads, n, n)).ctx(&op("capture"))?;
                attention.push((Some(space), time_w));
            }
            // 4. MLP per token; after the last block only the last sub-goal's
            // tokens are used (feature filtering).
            if i == last_block {
                t = t.narrow(1, s - 1, 1).ctx(&op("filter"))?;
            }
            t = (&t + block.mlp.forward(&block.norm2.forward(&t)?)?).ctx(&op("mlp residual"))?;
        }
        let last = self.norm.forward(&t)?.reshape((b, n, d)).ctx("filter")?;
        Ok(GoalEncoding { model: self.id, batch: b, kv, last, attention: capture.then_some(attention) })
    }

    /// The observation's pass, `obs` [B, 1, H, W] (preprocessed), against
    /// sub-goals already encoded by this network (with its weights as they
    /// are now: after a training step, encode again): the same output as
    /// `forward` of the observation and those sub-goals. `capture` needs an
    /// encoding made with `capture`.
    pub fn forward_encoded(&self, obs: &Tensor, goals: &GoalEncoding, capture: bool) -> Result<Output, PolicyError> {
        let cfg = &self.cfg;
        let (b, one, h, w) = obs.dims4().ctx("observation")?;
        if one != 1 || h != cfg.img_px || w != cfg.img_px {
            return Err(PolicyError::Input(format!(
                "an observation of shape [{b}, {one}, {h}, {w}], expected [B, 1, {px}, {px}]",
                px = cfg.img_px
            )));
        }
        // The same network (clones share its identity) means the same blocks.
        if goals.model != self.id {
            return Err(PolicyError::Input(
                "sub-goals encoded by another network: encode them with this one (encode_goals)".into(),
            ));
        }
        if b != goals.batch {
            return Err(PolicyError::Input(format!("{b} observations against sub-goals encoded for {}", goals.batch)));
        }
        let goal_attention = match (&goals.attention, capture) {
            (Some(a), true) => Some(a),
            (None, true) => {
                return Err(PolicyError::Input(
                    "attention asked for, but the sub-goals were encoded without it: encode them with capture".into(),
                ));
            }
            (_, false) => None,
        };
        let (d, g, n) = (cfg.dim, cfg.grid(), cfg.patches());
        let mut t = self.embed(obs, 0)?.reshape((b, n, d)).ctx("observation tokens")?;
        let mut attention = Vec::new();
        for (i, block) in self.blocks.iter().enumerate() {
            let op = |what: &str| format!("block {i} observation {what}");
            // 1. Space attention within the frame.
            let (a, space_w) = block.attn.forward(&block.norm1.forward(&t)?)?;
            t = (t + a).ctx(&op("space residual"))?;
            let mut cross_w = None;
            if let (Some(tl), Some((k, v))) = (&block.time, &goals.kv[i]) {
                // 3. Cross-attention to the sub-goals at the same patch position (inputs not normed).
                let q = t.reshape((b * n, 1, d)).ctx(&op("cross layout"))?;
                let (a, cw) = tl.fusion_attn.forward_kv(&q, k, v)?;
                let s = k.dim(2).ctx(&op("cross"))?;
                t = (q + tl.fusion_norm.forward(&a)?).and_then(|t| t.reshape((b, n, d))).ctx(&op("cross residual"))?;
                if capture {
                    cross_w = Some(cw.reshape((b, n, cfg.heads, s)).ctx(&op("capture"))?);
                }
            }
            // 4. MLP.
            t = (&t + block.mlp.forward(&block.norm2.forward(&t)?)?).ctx(&op("mlp residual"))?;
            if let Some(ga) = goal_attention {
                let (goal_space, time) = &ga[i];
                let own = space_w.reshape((b, 1, cfg.heads, n, n)).ctx(&op("capture"))?;
                let space = match goal_space {
                    Some(g) => Tensor::cat(&[&own, g], 1).ctx(&op("capture"))?,
                    None => own,
                };
                attention.push(BlockAttention { space, time: time.clone(), cross: cross_w });
            }
        }
        let t = self.norm.forward(&t)?;
        // Feature filtering: the observation's tokens and the last sub-goal's.
        let features = Tensor::cat(&[&t, &goals.last], D::Minus1)
            .and_then(|t| t.transpose(1, 2))
            .and_then(|t| t.contiguous())
            .and_then(|t| t.reshape((b, 2 * d, g, g)))
            .ctx("features")?;
        Ok(Output {
            pick_logits: self.pick.forward(&features)?,
            place_logits: self.place.forward(&features)?,
            features,
            attention: capture.then_some(attention),
        })
    }
}
