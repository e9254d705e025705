//! Every parameter's name and shape, and their initial values drawn from a
//! seeded RNG (candle's own initialisers use the thread RNG and cannot be
//! seeded).
//!
//! Initial values: linear and embedding weights from a normal distribution
//! of standard deviation 0.02 truncated at two deviations (timm's ViT
//! convention, which the published code uses); the decoder's 1x1
//! convolutions as PyTorch initialises a convolution (uniform in
//! +-1/sqrt(fan_in), weight and bias), since timm's initialiser touches
//! linear layers only; other biases 0; LayerNorm weights 1 and biases 0.
//! Each time branch starts as the identity: `temporal_fc` weight and bias
//! 0, as in the published code, and, our one departure, the cross-
//! attention's output LayerNorm `fusion_norm` with weight 0. With the
//! published weight of 1 that branch adds a unit-scale mix of the sub-goal
//! tokens to every observation token at step 0, drowning the observation's
//! own features: a tiny model then learns a constant heatmap for thousands
//! of steps, while with weight 0 it localises rectangle corners to a pixel
//! in a few hundred (core/policy/tests/train.rs). The weight still learns
//! (its gradient is not zero), and the branch opens as training needs it.

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{FoldsformerConfig, Variant};
use crate::error::{Context, PolicyError};

/// How a parameter starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Init {
    /// Truncated normal, standard deviation 0.02.
    Normal,
    /// All zeros.
    Zeros,
    /// All ones.
    Ones,
    /// Uniform in [-bound, bound] (PyTorch's default for convolutions:
    /// bound 1 / sqrt(fan_in), for weight and bias alike).
    Uniform(f32),
}

/// Every parameter: name (as the checkpoint's), shape, initial values.
pub fn param_specs(cfg: &FoldsformerConfig) -> Vec<(String, Vec<usize>, Init)> {
    let (d, p, f, n, m) = (cfg.dim, cfg.patch_px, cfg.frames, cfg.patches(), cfg.mlp_hidden);
    let mut out: Vec<(String, Vec<usize>, Init)> = Vec::new();
    let mut push = |name: String, shape: Vec<usize>, init| out.push((name, shape, init));
    push("patch_embed.weight".into(), vec![d, 1, p, p], Init::Normal);
    push("patch_embed.bias".into(), vec![d], Init::Zeros);
    push("pos_embed".into(), vec![1, n, d], Init::Normal);
    push("time_embed".into(), vec![1, f, d], Init::Normal);
    for i in 0..cfg.blocks {
        let b = |s: &str| format!("blocks.{i}.{s}");
        let norm = |name: &str, push: &mut dyn FnMut(String, Vec<usize>, Init)| {
            push(b(&format!("{name}.weight")), vec![d], Init::Ones);
            push(b(&format!("{name}.bias")), vec![d], Init::Zeros);
        };
        norm("norm1", &mut push);
        push(b("attn.qkv.weight"), vec![3 * d, d], Init::Normal);
        push(b("attn.proj.weight"), vec![d, d], Init::Normal);
        push(b("attn.proj.bias"), vec![d], Init::Zeros);
        if cfg.variant != Variant::NoTimeAttn {
            norm("temporal_norm1", &mut push);
            push(b("temporal_attn.qkv.weight"), vec![3 * d, d], Init::Normal);
            push(b("temporal_attn.proj.weight"), vec![d, d], Init::Normal);
            push(b("temporal_attn.proj.bias"), vec![d], Init::Zeros);
            push(b("temporal_fc.weight"), vec![d, d], Init::Zeros);
            push(b("temporal_fc.bias"), vec![d], Init::Zeros);
            for k in ["fc_q", "fc_k", "fc_v"] {
                push(b(&format!("fusion_attn.{k}.weight")), vec![d, d], Init::Normal);
            }
            push(b("fusion_attn.fc_o.weight"), vec![d, d], Init::Normal);
            push(b("fusion_attn.fc_o.bias"), vec![d], Init::Zeros);
            // Zero, unlike the published code's 1: see the module docs.
            push(b("fusion_norm.weight"), vec![d], Init::Zeros);
            push(b("fusion_norm.bias"), vec![d], Init::Zeros);
        }
        norm("norm2", &mut push);
        push(b("mlp.fc1.weight"), vec![m, d], Init::Normal);
        push(b("mlp.fc1.bias"), vec![m], Init::Zeros);
        push(b("mlp.fc2.weight"), vec![d, m], Init::Normal);
        push(b("mlp.fc2.bias"), vec![d], Init::Zeros);
    }
    push("norm.weight".into(), vec![d], Init::Ones);
    push("norm.bias".into(), vec![d], Init::Zeros);
    for head in ["decoder_pick", "decoder_place"] {
        let mut c = 2 * d;
        for (k, &w) in cfg.decoder_channels.iter().chain(std::iter::once(&1)).enumerate() {
            let bound = 1.0 / (c as f32).sqrt();
            push(format!("{head}.net.{}.weight", 2 * k), vec![w, c, 1, 1], Init::Uniform(bound));
            push(format!("{head}.net.{}.bias", 2 * k), vec![w], Init::Uniform(bound));
            c = w;
        }
    }
    out
}

/// Number of parameters.
pub fn param_count(cfg: &FoldsformerConfig) -> usize {
    param_specs(cfg).iter().map(|(_, s, _)| s.iter().product::<usize>()).sum()
}

/// A standard normal draw (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
}

/// A VarMap holding every parameter, drawn from `seed` in `param_specs` order.
pub fn init_varmap(cfg: &FoldsformerConfig, seed: u64, device: &Device) -> Result<VarMap, PolicyError> {
    cfg.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let varmap = VarMap::new();
    {
        let mut data = varmap.data().lock().map_err(|_| PolicyError::Input("the parameter map is poisoned".into()))?;
        for (name, shape, init) in param_specs(cfg) {
            let len: usize = shape.iter().product();
            let values: Vec<f32> = match init {
                Init::Zeros => vec![0.0; len],
                Init::Ones => vec![1.0; len],
                Init::Uniform(bound) => (0..len).map(|_| rng.random_range(-bound..=bound)).collect(),
                Init::Normal => (0..len)
                    .map(|_| {
                        loop {
                            let z = normal(&mut rng);
                            if z.abs() <= 2.0 {
                                break 0.02 * z;
                            }
                        }
                    })
                    .collect(),
            };
            let t = Tensor::from_vec(values, shape.as_slice(), device).ctx(&name)?;
            let var = Var::from_tensor(&t.to_dtype(DType::F32).ctx(&name)?).ctx(&name)?;
            data.insert(name, var);
        }
    }
    Ok(varmap)
}
