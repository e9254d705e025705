//! candle's eight-wide `exp` and `erf` (`candle_core::cpu::vmath`, used by
//! the fused softmax and GELU) give the scalar functions' values bit for
//! bit: one f32 bit pattern in 31 of all 2^32 (every exponent, both signs,
//! NaNs, infinities and subnormals among them), and slices of every length
//! up to 40 so that each tail is covered. `examples/vmath_sweep.rs` checks
//! all 2^32.

use candle_core::cpu::{erf::erf_f32, vmath};

fn same(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn check(name: &str, scalar: fn(f32) -> f32, slice: fn(&mut [f32])) {
    const BLOCK: usize = 1 << 14;
    let mut bad = Vec::new();
    let mut inputs = Vec::with_capacity(BLOCK);
    let flush = |inputs: &mut Vec<f32>, bad: &mut Vec<(f32, f32, f32)>| {
        let mut got = inputs.clone();
        slice(&mut got);
        for (&x, &g) in inputs.iter().zip(&got) {
            let want = scalar(x);
            if !same(want, g) && bad.len() < 10 {
                bad.push((x, want, g));
            }
        }
        inputs.clear();
    };
    for bits in (0..=u32::MAX).step_by(31) {
        inputs.push(f32::from_bits(bits));
        if inputs.len() == BLOCK {
            flush(&mut inputs, &mut bad);
        }
    }
    flush(&mut inputs, &mut bad);
    assert!(bad.is_empty(), "{name}: (x, scalar, slice) that differ: {bad:?}");

    // Every length to 40, so that every tail and a special value in any lane is met.
    let values: Vec<f32> = (0..40)
        .map(|i| [-3.7, 0.2, 90.0, -120.0, f32::NAN, 1.3, f32::INFINITY, -0.0][i % 8] * (1.0 + i as f32 / 64.0))
        .collect();
    for n in 0..=values.len() {
        let mut got = values[..n].to_vec();
        slice(&mut got);
        for (&x, &g) in values[..n].iter().zip(&got) {
            assert!(same(scalar(x), g), "{name}({x}) in a slice of {n}: scalar {}, slice {g}", scalar(x));
        }
    }
}

#[test]
fn eight_wide_exp_is_the_scalar_exp() {
    check("exp", f32::exp, vmath::exp_f32);
}

#[test]
fn eight_wide_erf_is_the_scalar_erf() {
    check("erf", erf_f32, vmath::erf_f32);
}
