//! LayerNorm and softmax with one backward op each (the CPU's training
//! step; docs/BENCHMARKS.md#against-pytorch).
//!
//! Written from candle's primitives, each of these is about ten ops
//! forward, and autograd runs about twenty more backward, each allocating
//! a tensor and the broadcasts reducing over strided dimensions. Here each
//! is one custom op. Its forward pass repeats the primitives' arithmetic
//! row by row, operation for operation (the same reductions, candle's
//! `vec_reduce_sum`, the same roundings in the same order), so inference
//! and the forward pass are bit for bit what the primitives give
//! (`tests/fused.rs` checks it on every shape the network uses); its
//! backward pass is the analytic gradient, one pass over contiguous rows:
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
//! and against autograd). Only contiguous f32 tensors on the CPU take this
//! path; others (CUDA, the f64 of the whole network's finite-difference
//! test) keep the primitives and their autograd.
//!
//! The exact GELU is fused too, forward and backward, bit for bit candle's
//! values and gradient. Softmax and GELU take their `exp` and `erf` eight
//! values at a time (`candle_core::cpu::vmath`), which gives the scalar
//! functions' values bit for bit (`tests/vmath.rs`).

use candle_core::cpu::kernels::sum_f32 as candle_sum;
use candle_core::cpu::vmath;
use candle_core::{CpuStorage, CustomOp1, CustomOp3, D, DType, Layout, Shape, Tensor};

/// The f32 values of a tensor, contiguous (copied only when it is not).
fn values(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

/// A tensor's f32 values, read in place where it is contiguous on the CPU
/// (a backward op's inputs: no copy, no fresh buffer), a contiguous copy
/// otherwise.
enum Values<'a> {
    Shared(candle_core::StorageRef<'a>, &'a Layout),
    Owned(Vec<f32>),
}

impl Values<'_> {
    fn of(t: &Tensor) -> candle_core::Result<Values<'_>> {
        if t.dtype() == DType::F32 && t.device().is_cpu() {
            let (storage, layout) = t.storage_and_layout();
            if layout.is_contiguous() {
                return Ok(Values::Shared(storage, layout));
            }
        }
        Ok(Values::Owned(values(t)?))
    }

    fn slice(&self) -> candle_core::Result<&[f32]> {
        match self {
            Values::Shared(storage, layout) => match &**storage {
                candle_core::Storage::Cpu(cpu) => slice_of(cpu, layout),
                _ => Err(candle_core::Error::Msg("fused op: values read on the CPU only".into())),
            },
            Values::Owned(v) => Ok(v),
        }
    }
}

/// The contiguous f32 values behind a custom op's input.
fn slice_of<'a>(storage: &'a CpuStorage, layout: &Layout) -> candle_core::Result<&'a [f32]> {
    let (start, end) = layout
        .contiguous_offsets()
        .ok_or_else(|| candle_core::Error::Msg("fused op: given a strided tensor".into()))?;
    Ok(&storage.as_slice::<f32>()?[start..end])
}

/// candle's maximum of a row (`max_keepdim`'s scan: the first value, then
/// each larger one).
fn candle_max(xs: &[f32]) -> f32 {
    let mut max = xs[0];
    for &v in xs {
        if max < v {
            max = v;
        }
    }
    max
}

/// Runs `f(k, chunk k)` over `out`'s chunks of `len` values, shared among
/// candle's own threads: the pool its element-wise ops and matrix products
/// run on. (On rayon's pool, its workers ran beside candle's, whose worker
/// spins between ops: three threads on two cores.) Each chunk's arithmetic
/// is the same on any thread; each lock is taken once, by one thread. One
/// thread where the calling rayon pool has one (a run's `threads = 1`).
fn share_chunks(out: &mut [f32], len: usize, f: impl Fn(usize, &mut [f32]) + Sync) {
    use std::sync::Mutex;
    // One thread where the matrix products take one (`shared_threads`).
    if candle_core::utils::shared_threads() < 2 {
        for (k, chunk) in out.chunks_mut(len.max(1)).enumerate() {
            f(k, chunk);
        }
        return;
    }
    let chunks: Vec<Mutex<&mut [f32]>> = out.chunks_mut(len.max(1)).map(Mutex::new).collect();
    candle_core::utils::barrier_pool().execute_chunked(chunks.len(), |range| {
        for k in range {
            let mut chunk = chunks[k].lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            f(k, &mut chunk);
        }
    });
}

/// Runs `row(r, out's row r, scratch of d values)` over all rows, shared
/// among candle's threads (`share_chunks`).
fn for_rows(out: &mut [f32], d: usize, row: impl Fn(usize, &mut [f32], &mut [f32]) + Sync) {
    // About 16k values a task: small enough to share, large enough to pay.
    let rows_per_task = ((1 << 14) / d).max(1);
    share_chunks(out, rows_per_task * d, |task, chunk| {
        let mut scratch = vec![0f32; d];
        for (k, y) in chunk.chunks_exact_mut(d).enumerate() {
            row(task * rows_per_task + k, y, &mut scratch);
        }
    });
}

/// Whether the fused ops can take these tensors: f32 on the CPU.
fn f32_on_cpu(ts: &[&Tensor]) -> bool {
    ts.iter().all(|t| t.device().is_cpu() && t.dtype() == DType::F32)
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
    let d = x.dim(D::Minus1)?;
    let shapes = w.dims() == [d] && b.dims() == [d] && d > 0;
    if !shapes || !f32_on_cpu(&[x, w, b]) || !w.is_contiguous() || !b.is_contiguous() {
        return layer_norm_value(x, w, b, eps);
    }
    if x.is_contiguous() {
        return x.apply_op3(w, b, LayerNormOp { eps, value: None });
    }
    // A strided x (a narrowed view, in training): candle's reductions sum
    // it in another order than a contiguous row, so its value stays the
    // primitives' own, carried into the graph by the op.
    if !(x.track_op() || w.track_op() || b.track_op()) {
        return layer_norm_value(x, w, b, eps);
    }
    let value = layer_norm_value(&x.detach(), &w.detach(), &b.detach(), eps)?.contiguous()?;
    x.apply_op3(w, b, LayerNormOp { eps, value: Some(value) })
}

struct LayerNormOp {
    eps: f64,
    /// The value when it was computed by the primitives (a strided x).
    value: Option<Tensor>,
}

impl CustomOp3 for LayerNormOp {
    fn name(&self) -> &'static str {
        "foldsformer-layer-norm"
    }

    /// `layer_norm_value`'s primitives, one row at a time: mean_keepdim is
    /// candle's sum times (1 / d) plus 0 (an affine op), var the same of the
    /// squares, then (var * 1 + eps), sqrt, recip, and the three broadcasts
    /// in their order.
    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        ws: &CpuStorage,
        wl: &Layout,
        bs: &CpuStorage,
        bl: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        if let Some(value) = &self.value {
            let (storage, layout) = value.storage_and_layout();
            return match &*storage {
                candle_core::Storage::Cpu(cpu) => {
                    Ok((CpuStorage::F32(slice_of(cpu, layout)?.to_vec()), value.shape().clone()))
                }
                _ => Err(candle_core::Error::Msg("fused op: a CPU op was given a tensor on another device".into())),
            };
        }
        let (x, w, b) = (slice_of(xs, xl)?, slice_of(ws, wl)?, slice_of(bs, bl)?);
        let d = w.len();
        let scale = (1f64 / d as f64) as f32;
        let eps = self.eps as f32;
        let mut out = vec![0f32; x.len()];
        for_rows(&mut out, d, |r, y, sq| {
            let xr = &x[r * d..(r + 1) * d];
            let mean = candle_sum(xr) * scale + 0.0;
            for j in 0..d {
                y[j] = xr[j] - mean;
                sq[j] = y[j] * y[j];
            }
            let var = candle_sum(sq) * scale + 0.0;
            let inv = (var * 1.0 + eps).sqrt().recip();
            for j in 0..d {
                y[j] = y[j] * inv * w[j] + b[j];
            }
        });
        Ok((CpuStorage::F32(out), xl.shape().clone()))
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
        let (xv, wv, gv) = (Values::of(x)?, Values::of(w)?, Values::of(grad)?);
        let (xv, wv, gv) = (xv.slice()?, wv.slice()?, gv.slice()?);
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
    // Attention's logits are always contiguous; anything else keeps the primitives.
    if x.rank() == 0 || x.dim(D::Minus1)? == 0 || !f32_on_cpu(&[x]) || !x.is_contiguous() {
        return candle_nn::ops::softmax(x, D::Minus1);
    }
    x.apply_op1(SoftmaxOp)
}

struct SoftmaxOp;

impl CustomOp1 for SoftmaxOp {
    fn name(&self) -> &'static str {
        "foldsformer-softmax"
    }

    /// `candle_nn::ops::softmax`'s primitives, one row at a time: the
    /// maximum, exp of the difference, candle's sum, the division.
    fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = slice_of(xs, xl)?;
        let d = xl.dims()[xl.dims().len() - 1];
        let mut out = vec![0f32; x.len()];
        for_rows(&mut out, d, |r, y, _| {
            let xr = &x[r * d..(r + 1) * d];
            let max = candle_max(xr);
            for j in 0..d {
                y[j] = xr[j] - max;
            }
            vmath::exp_f32(y);
            let den = candle_sum(y);
            for v in y.iter_mut() {
                *v /= den;
            }
        });
        Ok((CpuStorage::F32(out), xl.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let d = res.dim(D::Minus1)?;
        let (yv, gv) = (Values::of(res)?, Values::of(grad)?);
        let (yv, gv) = (yv.slice()?, gv.slice()?);
        let mut dx = vec![0f32; yv.len()];
        for_rows(&mut dx, d, |r, dxr, _| {
            let (yr, gr) = (&yv[r * d..(r + 1) * d], &gv[r * d..(r + 1) * d]);
            let dot: f32 = yr.iter().zip(gr).map(|(y, g)| y * g).sum();
            for ((o, y), g) in dxr.iter_mut().zip(yr).zip(gr) {
                *o = y * (g - dot);
            }
        });
        Ok(Some(Tensor::from_vec(dx, res.shape(), res.device())?))
    }
}

/// Exact (erf) GELU with one op forward and one backward. Both repeat
/// candle's arithmetic element for element, so the value and the gradient
/// are bit for bit those of `Tensor::gelu_erf` and its autograd:
/// forward `(erf(v / sqrt 2) + 1) * 0.5 * v` (candle's `GeluErf`), backward
/// candle's chain of eleven ops, `0.5 + 0.398942 exp(-v^2 / 2) v + 0.5
/// erf(v / sqrt 2)` times the incoming gradient, each step rounded as its
/// op rounds (an affine op is `v * mul + add`).
pub fn gelu_erf(x: &Tensor) -> candle_core::Result<Tensor> {
    if !f32_on_cpu(&[x]) || !x.is_contiguous() || x.elem_count() == 0 {
        return x.gelu_erf();
    }
    x.apply_op1(GeluOp)
}

/// Runs `f` on matching chunks of `out` and `xs` (and `gs`), shared among
/// candle's threads (`share_chunks`).
fn for_chunks(out: &mut [f32], xs: &[f32], gs: &[f32], f: impl Fn(&mut [f32], &[f32], &[f32]) + Sync) {
    const CHUNK: usize = 1 << 14;
    share_chunks(out, CHUNK, |k, o| {
        let range = k * CHUNK..k * CHUNK + o.len();
        f(o, &xs[range.clone()], if gs.is_empty() { &[] } else { &gs[range] })
    });
}

struct GeluOp;

impl CustomOp1 for GeluOp {
    fn name(&self) -> &'static str {
        "foldsformer-gelu-erf"
    }

    fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = slice_of(xs, xl)?;
        let mut out = vec![0f32; x.len()];
        for_chunks(&mut out, x, &[], |o, x, _| {
            for (o, &v) in o.iter_mut().zip(x) {
                *o = v * std::f32::consts::FRAC_1_SQRT_2;
            }
            vmath::erf_f32(o);
            for (o, &v) in o.iter_mut().zip(x) {
                *o = (*o + 1.) * 0.5 * v;
            }
        });
        Ok((CpuStorage::F32(out), xl.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let (xv, gv) = (Values::of(arg)?, Values::of(grad)?);
        let (xv, gv) = (xv.slice()?, gv.slice()?);
        // The constants as candle's affine ops turn them into f32.
        let (half, coef, inv_sqrt2) = (0.5f64 as f32, 0.398942f64 as f32, (1f64 / 2f64.sqrt()) as f32);
        let mut dx = vec![0f32; xv.len()];
        for_chunks(&mut dx, xv, gv, |o, x, g| {
            // exp and erf a block at a time, eight values at once (vmath).
            const BLOCK: usize = 256;
            let (mut exp_of, mut erf_of) = ([0f32; BLOCK], [0f32; BLOCK]);
            for ((o, x), g) in o.chunks_mut(BLOCK).zip(x.chunks(BLOCK)).zip(g.chunks(BLOCK)) {
                let (e, f) = (&mut exp_of[..o.len()], &mut erf_of[..o.len()]);
                for ((e, f), &a) in e.iter_mut().zip(f.iter_mut()).zip(x) {
                    *e = -(a * a) * half + 0.0; // neg_half_square
                    *f = a * inv_sqrt2 + 0.0;
                }
                vmath::exp_f32(e);
                vmath::erf_f32(f);
                for ((((o, &a), &g), &e), &f) in o.iter_mut().zip(x).zip(g).zip(e.iter()).zip(f.iter()) {
                    let scaled_exp_arg = (e * coef + 0.0) * a;
                    let erf_scaled_sqrt = f * half + 0.0;
                    let gelu_grad = (scaled_exp_arg * 1.0 + half) + erf_scaled_sqrt;
                    *o = g * gelu_grad;
                }
            }
        });
        Ok(Some(Tensor::from_vec(dx, arg.shape(), arg.device())?))
    }
}
