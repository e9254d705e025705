//! The one-op backward passes of LayerNorm and softmax (`fused`): the same
//! forward values as the primitives bit for bit, gradients equal to
//! autograd's through the primitives within float rounding, and to finite
//! differences of the loss.

use candle_core::{D, DType, Device, Tensor, Var};
use foldsformer_policy::fused;

fn rand(shape: &[usize], seed: u64) -> candle_core::Result<Tensor> {
    // A fixed pattern, not the global RNG: the same numbers on every run.
    let n: usize = shape.iter().product();
    let v: Vec<f32> =
        (0..n).map(|i| (((i as u64 * 2654435761 + seed * 97) % 1000) as f32 / 500.0 - 1.0) * 1.7).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
}

/// A loss that weighs every output differently.
fn loss(y: &Tensor, weights: &Tensor) -> candle_core::Result<Tensor> {
    (y * weights)?.sum_all()
}

fn max_rel(a: &Tensor, b: &Tensor) -> candle_core::Result<f32> {
    let (a, b) = (a.flatten_all()?.to_vec1::<f32>()?, b.flatten_all()?.to_vec1::<f32>()?);
    let scale = a.iter().chain(&b).fold(0f32, |m, v| m.max(v.abs())).max(1e-6);
    Ok(a.iter().zip(&b).map(|(x, y)| (x - y).abs() / scale).fold(0.0, f32::max))
}

#[test]
fn layer_norm_matches_the_primitives_and_finite_differences() -> candle_core::Result<()> {
    let (x, w, b) = (
        Var::from_tensor(&rand(&[3, 5, 24], 1)?)?,
        Var::from_tensor(&rand(&[24], 2)?)?,
        Var::from_tensor(&rand(&[24], 3)?)?,
    );
    let weights = rand(&[3, 5, 24], 4)?;
    let eps = 1e-6;
    // The forward value: the primitives', bit for bit.
    let fused_y = fused::layer_norm(x.as_tensor(), w.as_tensor(), b.as_tensor(), eps)?;
    let prim_y = fused::layer_norm_value(x.as_tensor(), w.as_tensor(), b.as_tensor(), eps)?;
    assert_eq!(fused_y.flatten_all()?.to_vec1::<f32>()?, prim_y.flatten_all()?.to_vec1::<f32>()?);
    // The gradients: autograd's through the primitives, within rounding.
    let g_fused = loss(&fused_y, &weights)?.backward()?;
    let g_prim = loss(&prim_y, &weights)?.backward()?;
    for (name, v) in [("x", &x), ("w", &w), ("b", &b)] {
        let (a, p) = (g_fused.get(v.as_tensor()).unwrap(), g_prim.get(v.as_tensor()).unwrap());
        let r = max_rel(a, p)?;
        assert!(r < 1e-5, "d loss / d {name}: {r} relative from autograd's");
    }
    // And finite differences of the loss, in f64 over the f32 op (central, h = 1e-2).
    for (name, v) in [("x", &x), ("w", &w), ("b", &b)] {
        let base = v.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        let grad = g_fused.get(v.as_tensor()).unwrap().flatten_all()?.to_vec1::<f32>()?;
        for k in [0, base.len() / 3, base.len() - 1] {
            let at = |delta: f32| -> candle_core::Result<f64> {
                let mut p = base.clone();
                p[k] += delta;
                let t = Tensor::from_vec(p, v.shape(), &Device::Cpu)?;
                let (xx, ww, bb) = match name {
                    "x" => (t, w.as_tensor().clone(), b.as_tensor().clone()),
                    "w" => (x.as_tensor().clone(), t, b.as_tensor().clone()),
                    _ => (x.as_tensor().clone(), w.as_tensor().clone(), t),
                };
                let y = fused::layer_norm_value(&xx, &ww, &bb, eps)?.to_dtype(DType::F64)?;
                loss(&y, &weights.to_dtype(DType::F64)?)?.to_scalar::<f64>()
            };
            let h = 1e-2;
            let fd = (at(h)? - at(-h)?) / (2.0 * h as f64);
            let err = (fd - grad[k] as f64).abs() / fd.abs().max(1.0);
            assert!(err < 2e-2, "d loss / d {name}[{k}]: finite differences {fd}, the op {}", grad[k]);
        }
    }
    Ok(())
}

#[test]
fn softmax_matches_the_primitives_and_finite_differences() -> candle_core::Result<()> {
    let x = Var::from_tensor(&rand(&[2, 3, 7, 9], 5)?)?;
    let weights = rand(&[2, 3, 7, 9], 6)?;
    let fused_y = fused::softmax_last_dim(x.as_tensor())?;
    let prim_y = candle_nn::ops::softmax(x.as_tensor(), D::Minus1)?;
    assert_eq!(fused_y.flatten_all()?.to_vec1::<f32>()?, prim_y.flatten_all()?.to_vec1::<f32>()?);
    let g_fused = loss(&fused_y, &weights)?.backward()?;
    let g_prim = loss(&prim_y, &weights)?.backward()?;
    let (a, p) = (g_fused.get(x.as_tensor()).unwrap(), g_prim.get(x.as_tensor()).unwrap());
    let r = max_rel(a, p)?;
    assert!(r < 1e-5, "d loss / d x: {r} relative from autograd's");
    let base = x.as_tensor().flatten_all()?.to_vec1::<f32>()?;
    let grad = a.flatten_all()?.to_vec1::<f32>()?;
    for k in [0, 50, base.len() - 1] {
        let at = |delta: f32| -> candle_core::Result<f64> {
            let mut p = base.clone();
            p[k] += delta;
            let t = Tensor::from_vec(p, x.shape(), &Device::Cpu)?;
            let y = candle_nn::ops::softmax(&t, D::Minus1)?.to_dtype(DType::F64)?;
            loss(&y, &weights.to_dtype(DType::F64)?)?.to_scalar::<f64>()
        };
        let h = 1e-2;
        let fd = (at(h)? - at(-h)?) / (2.0 * h as f64);
        let err = (fd - grad[k] as f64).abs() / fd.abs().max(1.0);
        assert!(err < 2e-2, "d loss / d x[{k}]: finite differences {fd}, the op {}", grad[k]);
    }
    Ok(())
}

fn bits(t: &Tensor) -> candle_core::Result<Vec<u32>> {
    Ok(t.flatten_all()?.to_vec1::<f32>()?.iter().map(|v| v.to_bits()).collect())
}

/// The fused forward passes repeat the primitives' arithmetic: bit for bit
/// on every shape the network uses (the `cpu` and `paper` presets' rows,
/// the training batch's, large enough to be shared among threads) and on
/// odd widths, with and without a gradient being tracked.
#[test]
fn fused_forwards_are_the_primitives_bit_for_bit() -> candle_core::Result<()> {
    for (k, shape) in [vec![1960, 128], vec![8, 49, 128], vec![4, 5, 49, 256], vec![3, 1, 7], vec![5, 33], vec![2, 1]]
        .into_iter()
        .enumerate()
    {
        let d = shape[shape.len() - 1];
        let x = (rand(&shape, 10 + k as u64)? * 3.0)?;
        let (w, b) = (rand(&[d], 20 + k as u64)?, rand(&[d], 30 + k as u64)?);
        let want = fused::layer_norm_value(&x, &w, &b, 1e-6)?;
        assert_eq!(bits(&fused::layer_norm(&x, &w, &b, 1e-6)?)?, bits(&want)?, "LayerNorm of {shape:?}");
        let xv = Var::from_tensor(&x)?;
        let tracked = fused::layer_norm(xv.as_tensor(), &w, &b, 1e-6)?;
        assert_eq!(bits(&tracked)?, bits(&want)?, "LayerNorm of {shape:?}, tracked");
    }
    // A narrowed view (the last block's last sub-goal, in training): the
    // primitives' own value, summed in the strided order.
    let x = rand(&[8, 5, 49, 128], 50)?.narrow(1, 4, 1)?;
    assert!(!x.is_contiguous());
    let (w, b) = (rand(&[128], 51)?, rand(&[128], 52)?);
    let want = fused::layer_norm_value(&x, &w, &b, 1e-6)?;
    assert_eq!(bits(&fused::layer_norm(&x, &w, &b, 1e-6)?)?, bits(&want)?, "LayerNorm of a view");
    let xv = Var::from_tensor(&rand(&[8, 5, 49, 128], 50)?)?;
    let view = xv.as_tensor().narrow(1, 4, 1)?;
    assert_eq!(bits(&fused::layer_norm(&view, &w, &b, 1e-6)?)?, bits(&want)?, "LayerNorm of a view, tracked");
    for (k, shape) in
        [vec![40, 8, 49, 49], vec![392, 8, 5, 5], vec![392, 8, 1, 5], vec![6, 196], vec![3, 1]].into_iter().enumerate()
    {
        let x = (rand(&shape, 40 + k as u64)? * 9.0)?;
        let want = candle_nn::ops::softmax(&x, D::Minus1)?;
        assert_eq!(bits(&fused::softmax_last_dim(&x)?)?, bits(&want)?, "softmax of {shape:?}");
        let xv = Var::from_tensor(&x)?;
        assert_eq!(bits(&fused::softmax_last_dim(xv.as_tensor())?)?, bits(&want)?, "softmax of {shape:?}, tracked");
    }
    Ok(())
}

/// GELU's op repeats candle's arithmetic forward and backward: the value
/// and the gradient equal `gelu_erf` and its autograd exactly (an exact
/// zero's sign aside), on the MLP's hidden shapes and odd sizes.
#[test]
fn gelu_is_candles_forward_and_backward_exactly() -> candle_core::Result<()> {
    for (k, shape) in [vec![1960, 512], vec![245, 1024], vec![3, 7], vec![1]].into_iter().enumerate() {
        let x = Var::from_tensor(&(rand(&shape, 60 + k as u64)? * 4.0)?)?;
        let weights = rand(&shape, 70 + k as u64)?;
        let ours = fused::gelu_erf(x.as_tensor())?;
        let theirs = x.as_tensor().gelu_erf()?;
        assert_eq!(bits(&ours)?, bits(&theirs)?, "GELU of {shape:?}");
        let g_ours = loss(&ours, &weights)?.backward()?;
        let g_theirs = loss(&theirs, &weights)?.backward()?;
        let (a, b) = (g_ours.get(x.as_tensor()).unwrap(), g_theirs.get(x.as_tensor()).unwrap());
        assert_eq!(a.flatten_all()?.to_vec1::<f32>()?, b.flatten_all()?.to_vec1::<f32>()?, "d GELU of {shape:?}");
        // And finite differences of GELU itself, in f64.
        let (xs, ws, gs) = (
            x.as_tensor().flatten_all()?.to_vec1::<f32>()?,
            weights.flatten_all()?.to_vec1::<f32>()?,
            a.flatten_all()?.to_vec1::<f32>()?,
        );
        for i in [0, xs.len() / 2, xs.len() - 1] {
            let gelu = |v: f64| -> candle_core::Result<f64> {
                Tensor::new(&[v], &Device::Cpu)?.gelu_erf()?.to_vec1::<f64>().map(|y| y[0])
            };
            let (v, h) = (xs[i] as f64, 1e-4);
            let fd = (gelu(v + h)? - gelu(v - h)?) / (2.0 * h) * ws[i] as f64;
            assert!((fd - gs[i] as f64).abs() < 1e-3 * fd.abs().max(1.0), "d GELU at {v}: {fd} against {}", gs[i]);
        }
    }
    Ok(())
}
