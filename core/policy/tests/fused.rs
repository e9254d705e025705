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
