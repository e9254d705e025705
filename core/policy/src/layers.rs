//! The network's layers, each a small struct built from a `VarBuilder` so
//! that the struct tree is the checkpoint's tensor names (the published
//! code's names: `blocks.3.temporal_attn.qkv.weight`, ...).
//!
//! LayerNorm and attention are written from primitives: candle 0.11's own
//! `LayerNorm`, `softmax_last_dim` and `sdpa` pass no gradient. LayerNorm,
//! softmax and GELU then run as one op each, forward and backward
//! (`fused`), their values bit for bit the primitives'.

use candle_core::{D, Tensor};
use candle_nn::VarBuilder;

use crate::error::{Context, PolicyError};

/// y = x W^T (+ b), with PyTorch's [out, in] weight layout.
#[derive(Debug, Clone)]
pub struct Linear {
    weight_t: Tensor,
    bias: Option<Tensor>,
}

impl Linear {
    /// A linear layer of `vb` (`weight`, and `bias` when `bias`).
    pub fn new(vb: VarBuilder, inp: usize, out: usize, bias: bool) -> Result<Self, PolicyError> {
        let weight = vb.get((out, inp), "weight").ctx(&format!("{} weight", vb.prefix()))?;
        let bias = if bias { Some(vb.get(out, "bias").ctx(&format!("{} bias", vb.prefix()))?) } else { None };
        Ok(Self { weight_t: weight.t().ctx("transpose")?, bias })
    }

    /// Applies the layer to the last dimension (as one matrix product over
    /// all leading dimensions: broadcasting the weight would copy it per batch).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor, PolicyError> {
        let dims = x.dims().to_vec();
        let inp = dims[dims.len() - 1];
        let rows: usize = dims[..dims.len() - 1].iter().product();
        let mut out_dims = dims.clone();
        let out = self.weight_t.dim(1).ctx("linear")?;
        *out_dims.last_mut().unwrap_or(&mut 0) = out;
        let y = x.reshape((rows, inp)).and_then(|x| x.matmul(&self.weight_t)).ctx("linear")?;
        let y = match &self.bias {
            // The bias as a product of a column of ones and the bias row:
            // the same sums as a broadcast add, bit for bit (1 x b is b),
            // and its gradient is then a matrix product over the rows
            // instead of candle's strided reduction (BENCHMARKS.md#against-pytorch).
            Some(b) => {
                let ones = Tensor::ones((rows, 1), y.dtype(), y.device()).ctx("linear bias")?;
                let full = ones.matmul(&b.reshape((1, out)).ctx("linear bias")?).ctx("linear bias")?;
                (y + full).ctx("linear bias")?
            }
            None => y,
        };
        y.reshape(out_dims).ctx("linear")
    }
}

/// LayerNorm over the last dimension, from primitives.
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
    eps: f64,
}

impl LayerNorm {
    /// A LayerNorm of `vb` (`weight`, `bias`).
    pub fn new(vb: VarBuilder, dim: usize, eps: f64) -> Result<Self, PolicyError> {
        Ok(Self {
            weight: vb.get(dim, "weight").ctx(&format!("{} weight", vb.prefix()))?,
            bias: vb.get(dim, "bias").ctx(&format!("{} bias", vb.prefix()))?,
            eps,
        })
    }

    /// Normalises the last dimension (`fused::layer_norm`: these
    /// primitives' value, one backward op).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor, PolicyError> {
        crate::fused::layer_norm(x, &self.weight, &self.bias, self.eps).ctx("layernorm")
    }
}

/// Splits [N, T, D] into heads [N, H, T, D/H].
fn heads(x: &Tensor, h: usize) -> Result<Tensor, PolicyError> {
    let (n, t, d) = x.dims3().ctx("heads")?;
    x.reshape((n, t, h, d / h)).and_then(|x| x.transpose(1, 2)).and_then(|x| x.contiguous()).ctx("heads")
}

/// Joins heads [N, H, T, D/H] into [N, T, D].
fn unheads(x: &Tensor) -> Result<Tensor, PolicyError> {
    let (n, h, t, hd) = x.dims4().ctx("unheads")?;
    x.transpose(1, 2).and_then(|x| x.contiguous()).and_then(|x| x.reshape((n, t, h * hd))).ctx("unheads")
}

/// softmax(q k^T scale) v, per head; also returns the weights.
fn attend(q: &Tensor, k: &Tensor, v: &Tensor, scale: f64) -> Result<(Tensor, Tensor), PolicyError> {
    let kt = k.transpose(2, 3).and_then(|k| k.contiguous()).ctx("attention")?;
    let logits = q.matmul(&kt).and_then(|a| a * scale).ctx("attention logits")?;
    let weights = crate::fused::softmax_last_dim(&logits).ctx("attention softmax")?;
    let out = weights.matmul(v).ctx("attention values")?;
    Ok((out, weights))
}

/// Multi-head self-attention with one qkv projection (no bias), scale
/// 1 / sqrt(head width), and an output projection with bias.
#[derive(Debug, Clone)]
pub struct SelfAttention {
    qkv: Linear,
    proj: Linear,
    heads: usize,
    dim: usize,
}

impl SelfAttention {
    /// The layer of `vb` (`qkv`, `proj`).
    pub fn new(vb: VarBuilder, dim: usize, heads: usize) -> Result<Self, PolicyError> {
        Ok(Self {
            qkv: Linear::new(vb.pp("qkv"), dim, 3 * dim, false)?,
            proj: Linear::new(vb.pp("proj"), dim, dim, true)?,
            heads,
            dim,
        })
    }

    /// x [N, T, D] -> ([N, T, D], weights [N, H, T, T]).
    pub fn forward(&self, x: &Tensor) -> Result<(Tensor, Tensor), PolicyError> {
        let qkv = self.qkv.forward(x)?;
        let d = self.dim;
        let part = |k: usize| qkv.narrow(D::Minus1, k * d, d).ctx("qkv split").and_then(|t| heads(&t, self.heads));
        let (q, k, v) = (part(0)?, part(1)?, part(2)?);
        let scale = 1.0 / ((d / self.heads) as f64).sqrt();
        let (out, weights) = attend(&q, &k, &v, scale)?;
        Ok((self.proj.forward(&unheads(&out)?)?, weights))
    }
}

/// The time cross-attention: separate q, k, v projections (no bias), scale
/// 1 / sqrt(D) (the published code's), output projection with bias.
#[derive(Debug, Clone)]
pub struct CrossAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    heads: usize,
    dim: usize,
}

impl CrossAttention {
    /// The layer of `vb` (`fc_q`, `fc_k`, `fc_v`, `fc_o`).
    pub fn new(vb: VarBuilder, dim: usize, heads: usize) -> Result<Self, PolicyError> {
        Ok(Self {
            q: Linear::new(vb.pp("fc_q"), dim, dim, false)?,
            k: Linear::new(vb.pp("fc_k"), dim, dim, false)?,
            v: Linear::new(vb.pp("fc_v"), dim, dim, false)?,
            o: Linear::new(vb.pp("fc_o"), dim, dim, true)?,
            heads,
            dim,
        })
    }

    /// The keys and values of `kv` [N, Tk, D], split into heads [N, H, Tk, D/H]:
    /// what `forward_kv` needs, computed once for inputs that do not change.
    pub fn keys_values(&self, kv: &Tensor) -> Result<(Tensor, Tensor), PolicyError> {
        Ok((heads(&self.k.forward(kv)?, self.heads)?, heads(&self.v.forward(kv)?, self.heads)?))
    }

    /// query [N, Tq, D] against the keys and values of `keys_values` ->
    /// ([N, Tq, D], weights [N, H, Tq, Tk]).
    pub fn forward_kv(&self, query: &Tensor, k: &Tensor, v: &Tensor) -> Result<(Tensor, Tensor), PolicyError> {
        let q = heads(&self.q.forward(query)?, self.heads)?;
        let (out, weights) = attend(&q, k, v, 1.0 / (self.dim as f64).sqrt())?;
        Ok((self.o.forward(&unheads(&out)?)?, weights))
    }
}

/// fc2(GELU(fc1(x))), exact (erf) GELU.
#[derive(Debug, Clone)]
pub struct Mlp {
    fc1: Linear,
    fc2: Linear,
}

impl Mlp {
    /// The layer of `vb` (`fc1`, `fc2`).
    pub fn new(vb: VarBuilder, dim: usize, hidden: usize) -> Result<Self, PolicyError> {
        Ok(Self {
            fc1: Linear::new(vb.pp("fc1"), dim, hidden, true)?,
            fc2: Linear::new(vb.pp("fc2"), hidden, dim, true)?,
        })
    }

    /// Applies the MLP to the last dimension.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor, PolicyError> {
        let h = crate::fused::gelu_erf(&self.fc1.forward(x)?).ctx("gelu")?;
        self.fc2.forward(&h)
    }
}
