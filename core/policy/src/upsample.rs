//! Differentiable bilinear x2 upsampling with PyTorch's `align_corners =
//! False` semantics, as two matrix products `A_h X A_w^T`.
//!
//! Output index `o` of a side of length `2n` samples input coordinate
//! `s = max(0, (o + 0.5) / 2 - 0.5)`; it blends `floor(s)` and the next
//! index (clamped to `n - 1`) with weights `1 - (s - floor(s))` and
//! `s - floor(s)`. candle's own `upsample_bilinear2d` has no backward pass;
//! matrix products do.

use candle_core::{Device, Tensor};

use crate::error::{Context, PolicyError};

/// The `2n x n` interpolation matrix of one side.
pub fn upsample_matrix(n: usize) -> Vec<f32> {
    interpolation_matrix(n, 2 * n)
}

/// The `m x n` matrix (row-major) that resamples a side of `n` values to
/// `m` with the same half-pixel rule at any ratio: output `o` samples
/// `s = max(0, (o + 0.5) n / m - 0.5)`, the last value held past the end.
pub fn interpolation_matrix(n: usize, m: usize) -> Vec<f32> {
    let ratio = n as f32 / m as f32;
    let mut a = vec![0.0f32; m * n];
    for o in 0..m {
        let s = ((o as f32 + 0.5) * ratio - 0.5).max(0.0);
        let i0 = (s.floor() as usize).min(n - 1);
        let i1 = (i0 + 1).min(n - 1);
        let t = s - i0 as f32;
        a[o * n + i0] += 1.0 - t;
        a[o * n + i1] += t;
    }
    a
}

/// Upsamples `x` [.., h, w] to [.., 2h, 2w].
pub fn upsample2x(x: &Tensor) -> Result<Tensor, PolicyError> {
    let dims = x.dims();
    let (h, w) = (dims[dims.len() - 2], dims[dims.len() - 1]);
    let dev: &Device = x.device();
    let matrix = |n: usize| {
        Tensor::from_vec(upsample_matrix(n), (2 * n, n), dev).and_then(|m| m.to_dtype(x.dtype())).ctx("upsample matrix")
    };
    let (ah, aw) = (matrix(h)?, matrix(w)?);
    let aw_t = aw.t().ctx("upsample")?;
    ah.broadcast_matmul(x).and_then(|y| y.broadcast_matmul(&aw_t)).ctx("upsample")
}
