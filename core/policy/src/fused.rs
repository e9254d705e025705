//! LayerNorm and softmax with one backward op each (the CPU's training
//! step; docs/BENCHMARKS.md#against-pytorch).
//!
//! Written from candle's primitives, each of these is about ten ops
//! forward, and autograd runs about twenty more backward, each allocating
//! a tensor and the broadcasts reducing over strided dimensions. Here the
//! forward value is computed by exactly the same primitives, on detached
//! inputs, so inference and the forward pass are bit for bit what they
//! were; a custom op then carries that value into the graph with the
//! analytic gradient, computed in one pass over contiguous rows:
//!
//! - LayerNorm, y = (x - mean) / sqrt(var + eps) * w + b over the last
//!   dimension: with xhat = (x - mean) * rstd and g = dy * w,
//!   dx = rstd * (g - mean(g) - xhat * mean(g * xhat)), dw = sum over rows of
//!   dy * xhat, db = sum over rows of dy;
//! - softmax over the last dimension: dx = y * (dy - sum(dy * y)).
//!
//! The gradients are the same mathematics as autograd's through the
//! primitives, summed in another order: equal within float rounding, not
//! bit for bit (`tests/fused.rs` checks them against finite differences
//! and against autograd). Only f32 tensors on the CPU take this path;
//! others (CUDA, the f64 of the whole network's finite-difference test)
//! keep the primitives and their autograd.

use candle_core::{CpuStorage, CustomOp1, CustomOp3, D, DType, Layout, Shape, Storage, Tensor};

/// The f32 values of a tensor, contiguous (copied only when it is not).
fn values(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

/// The storage of a computed value, for a custom op's forward to hand on.
fn storage_of(t: &Tensor) -> candle_core::Result<(CpuStorage, Shape)> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        Storage::Cpu(cpu) => {
            let v = cpu.as_slice::<f32>()?;
            let (start, end) = layout
                .contiguous_offsets()
                .ok_or_else(|| candle_core::Error::Msg("fused op: a contiguous tensor has no offsets".into()))?;
            Ok((CpuStorage::F32(v[start..end].to_vec()), t.shape().clone()))
        }
        _ => Err(candle_core::Error::Msg("fused op: a CPU-only op was given a tensor on another device".into())),
    }
}

/// LayerNorm's value, from primitives (as `layers::LayerNorm` always computed it).
pub fn layer_norm_value(x: &Tensor, w: &Tensor, b: &Tensor, eps: f64) -> candle_core::Result<Tensor> {
    let mean = x.mean_keepdim(D::Minus1)?;
    let xc = x.broadcast_sub(&mean)?;
    let var = xc.sqr()?.mean_keepdim(D::Minus1)?;
    let inv = (var + eps)?.sqrt()?.recip()?;
    xc.broadcast_mul(&inv)?.broadcast_mul(w)?.broadcast_add(b)
}

/// LayerNorm over the last dimension with its analytic gradient (module docs).
pub fn layer_norm(x: &Tensor, w: &Tensor, b: &Tensor, eps: f64) -> candle_core::Result<Tensor> {
    let tracked = x.track_op() || w.track_op() || b.track_op();
    let f32s = [x, w, b].iter().all(|t| t.dtype() == DType::F32);
    if !tracked || !x.device().is_cpu() || !f32s {
        return layer_norm_value(x, w, b, eps);
    }
    let y = layer_norm_value(&x.detach(), &w.detach(), &b.detach(), eps)?;
    x.apply_op3(w, b, LayerNormOp { y, eps })
}

struct LayerNormOp {
    y: Tensor,
    eps: f64,
}

impl CustomOp3 for LayerNormOp {
    fn name(&self) -> &'static str {
        "foldsformer-layer-norm"
    }

    fn cpu_fwd(
        &self,
        _: &CpuStorage,
        _: &Layout,
        _: &CpuStorage,
        _: &Layout,
        _: &CpuStorage,
        _: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        storage_of(&self.y)
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let d = x.dim(D::Minus1)?;
        let (xv, wv, gv) = (values(x)?, values(w)?, values(grad)?);
        let rows = xv.len() / d.max(1);
        let mut dx = vec![0f32; xv.len()];
        let mut dw = vec![0f32; d];
        let mut db = vec![0f32; d];
        let mut xhat = vec![0f32; d];
        let n = d as f32;
        for r in 0..rows {
            let (xs, gs) = (&xv[r * d..(r + 1) * d], &gv[r * d..(r + 1) * d]);
            let mean = xs.iter().sum::<f32>() / n;
            let var = xs.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
            let rstd = 1.0 / (var + self.eps as f32).sqrt();
            let (mut mean_g, mut mean_gx) = (0f32, 0f32);
            for j in 0..d {
                xhat[j] = (xs[j] - mean) * rstd;
                let g = gs[j] * wv[j];
                mean_g += g;
                mean_gx += g * xhat[j];
                dw[j] += gs[j] * xhat[j];
                db[j] += gs[j];
            }
            let (mean_g, mean_gx) = (mean_g / n, mean_gx / n);
            for j in 0..d {
                dx[r * d + j] = rstd * (gs[j] * wv[j] - mean_g - xhat[j] * mean_gx);
            }
        }
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, x.shape(), dev)?),
            Some(Tensor::from_vec(dw, w.shape(), dev)?),
            Some(Tensor::from_vec(db, w.shape(), dev)?),
        ))
    }
}

/// Softmax over the last dimension with its analytic gradient (module docs);
/// the value is `candle_nn::ops::softmax`'s.
pub fn softmax_last_dim(x: &Tensor) -> candle_core::Result<Tensor> {
    if !x.track_op() || !x.device().is_cpu() || x.dtype() != DType::F32 {
        return candle_nn::ops::softmax(x, D::Minus1);
    }
    let y = candle_nn::ops::softmax(&x.detach(), D::Minus1)?;
    x.apply_op1(SoftmaxOp { y })
}

struct SoftmaxOp {
    y: Tensor,
}

impl CustomOp1 for SoftmaxOp {
    fn name(&self) -> &'static str {
        "foldsformer-softmax"
    }

    fn cpu_fwd(&self, _: &CpuStorage, _: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        storage_of(&self.y)
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let d = res.dim(D::Minus1)?;
        let (yv, gv) = (values(res)?, values(grad)?);
        let mut dx = vec![0f32; yv.len()];
        for ((dxr, yr), gr) in dx.chunks_exact_mut(d).zip(yv.chunks_exact(d)).zip(gv.chunks_exact(d)) {
            let dot: f32 = yr.iter().zip(gr).map(|(y, g)| y * g).sum();
            for ((o, y), g) in dxr.iter_mut().zip(yr).zip(gr) {
                *o = y * (g - dot);
            }
        }
        Ok(Some(Tensor::from_vec(dx, res.shape(), res.device())?))
    }
}
