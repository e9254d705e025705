//! Weights of one network moved to another input size: the same patches,
//! width, depth and decoders, a finer or coarser grid of patches. Only
//! the learnable position embedding depends on the grid; it is resampled
//! bilinearly (half-pixel centres, as PyTorch's `align_corners=False`),
//! the usual way to fine-tune a vision transformer at another resolution.

use std::collections::HashMap;

use candle_core::Tensor;

use crate::config::FoldsformerConfig;
use crate::error::{Context, PolicyError};
use crate::upsample::interpolation_matrix;

/// The name of the position embedding in a checkpoint.
pub const POS_EMBED: &str = "pos_embed";

/// `weights` of the network `from`, for the network `to`. The two must
/// differ in `img_px` alone; the position embedding `[1, g*g, D]` goes
/// from `from`'s grid to `to`'s, every other tensor is kept as it is.
pub fn resample_grid(
    weights: &HashMap<String, Tensor>,
    from: &FoldsformerConfig,
    to: &FoldsformerConfig,
    origin: &str,
) -> Result<HashMap<String, Tensor>, PolicyError> {
    let same_but_size = FoldsformerConfig { img_px: to.img_px, ..from.clone() };
    if &same_but_size != to {
        return Err(PolicyError::Input(format!(
            "{origin} is another network than the configured one in more than its input size ({} px there, {} px here): \
             only img_px may differ when weights move to another resolution",
            from.img_px, to.img_px
        )));
    }
    let pos =
        weights.get(POS_EMBED).ok_or_else(|| PolicyError::Input(format!("{origin} has no tensor {POS_EMBED}")))?;
    let (g0, g1, d) = (from.grid(), to.grid(), from.dim);
    if pos.dims() != [1, g0 * g0, d] {
        return Err(PolicyError::Input(format!(
            "{origin}: {POS_EMBED} has shape {:?}, expected [1, {}, {d}] for {} px",
            pos.dims(),
            g0 * g0,
            from.img_px
        )));
    }
    let resampled = resample_square(pos, g0, g1, d).ctx(POS_EMBED)?;
    let mut out = weights.clone();
    out.insert(POS_EMBED.to_string(), resampled);
    Ok(out)
}

/// `x` [1, g0*g0, d], a `g0 x g0` grid of `d`-vectors in row-major order,
/// sampled at the centres of a `g1 x g1` grid over the same square:
/// [1, g1*g1, d], bilinear with half-pixel centres (`interpolation_matrix`).
pub fn resample_square(x: &Tensor, g0: usize, g1: usize, d: usize) -> candle_core::Result<Tensor> {
    let a = Tensor::from_vec(interpolation_matrix(g0, g1), (g1, g0), x.device())?;
    let grid = x.reshape((g0, g0, d))?.permute((2, 0, 1))?.contiguous()?;
    let out = a.broadcast_matmul(&grid)?.broadcast_matmul(&a.t()?)?;
    out.permute((1, 2, 0))?.contiguous()?.reshape((1, g1 * g1, d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn grid(values: Vec<f32>, g: usize, d: usize) -> Tensor {
        Tensor::from_vec(values, (1, g * g, d), &Device::Cpu).unwrap()
    }

    fn values(t: &Tensor) -> Vec<f32> {
        t.flatten_all().unwrap().to_vec1().unwrap()
    }

    #[test]
    fn a_grid_resampled_to_its_own_size_is_unchanged() {
        let v: Vec<f32> = (0..3 * 3 * 2).map(|i| i as f32 * 0.5 - 2.0).collect();
        assert_eq!(values(&resample_square(&grid(v.clone(), 3, 2), 3, 3, 2).unwrap()), v);
    }

    #[test]
    fn doubling_follows_the_half_pixel_formula() {
        // A 2 x 2 grid, one channel: 0 1 / 2 3. At 4 x 4 the centres sit at
        // source coordinates -0.25, 0.25, 0.75, 1.25, held to [0, 1].
        let out = values(&resample_square(&grid(vec![0.0, 1.0, 2.0, 3.0], 2, 1), 2, 4, 1).unwrap());
        let axis = [0.0, 0.25, 0.75, 1.0];
        for r in 0..4 {
            for c in 0..4 {
                let want = 2.0 * axis[r] + axis[c];
                assert!((out[r * 4 + c] - want).abs() < 1e-6, "({r}, {c}): {} against {want}", out[r * 4 + c]);
            }
        }
    }

    #[test]
    fn a_ramp_stays_a_ramp_and_a_constant_stays_constant() {
        // Channel 0: 3 * col, channel 1: 7 everywhere; 7 x 7 to 14 x 14.
        let (g0, g1) = (7, 14);
        let v: Vec<f32> = (0..g0 * g0).flat_map(|i| [3.0 * (i % g0) as f32, 7.0]).collect();
        let out = values(&resample_square(&grid(v, g0, 2), g0, g1, 2).unwrap());
        for r in 0..g1 {
            for c in 0..g1 {
                let x = ((c as f32 + 0.5) * 0.5 - 0.5).clamp(0.0, 6.0);
                assert!((out[(r * g1 + c) * 2] - 3.0 * x).abs() < 1e-5);
                assert!((out[(r * g1 + c) * 2 + 1] - 7.0).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn only_the_position_embedding_moves_and_other_networks_are_refused() {
        let from = FoldsformerConfig {
            img_px: 16,
            patch_px: 4,
            dim: 8,
            heads: 2,
            mlp_hidden: 16,
            blocks: 1,
            decoder_channels: vec![8, 8],
            ..FoldsformerConfig::cpu()
        };
        let to = FoldsformerConfig { img_px: 32, ..from.clone() };
        let mut w = HashMap::new();
        w.insert(POS_EMBED.to_string(), grid(vec![1.5; 16 * 8], 4, 8));
        w.insert("other".to_string(), grid(vec![2.0; 8], 1, 8));
        let out = resample_grid(&w, &from, &to, "run").unwrap();
        assert_eq!(out[POS_EMBED].dims(), &[1, 64, 8]);
        assert!(values(&out[POS_EMBED]).iter().all(|&x| (x - 1.5).abs() < 1e-6));
        assert_eq!(values(&out["other"]), vec![2.0; 8]);
        let wider = FoldsformerConfig { dim: 16, ..to.clone() };
        let err = resample_grid(&w, &from, &wider, "run").unwrap_err().to_string();
        assert!(err.contains("more than its input size"), "{err}");
    }
}
