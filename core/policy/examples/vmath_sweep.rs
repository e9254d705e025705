//! Checks candle's eight-wide `exp` and `erf` (`candle_core::cpu::vmath`,
//! vendor/README.md) against the scalar functions on every f32 there is,
//! 2^32 bit patterns, and times both. A mismatch is printed and fails the
//! run. `tests/vmath.rs` checks one pattern in 31 on every test run; this is
//! the whole sweep, about a minute on two threads. Then it times both on
//! the range the network gives each.
//!
//! `cargo run --release -p foldsformer-policy --example vmath_sweep`

use std::time::Instant;

use candle_core::cpu::{erf::erf_f32, vmath};

type Scalar = fn(f32) -> f32;
type Slice = fn(&mut [f32]);

fn main() -> Result<(), String> {
    println!("eight-wide path on this CPU: {}", vmath::vectorised());
    let funcs: [(&str, Scalar, Slice); 2] = [("exp", f32::exp, vmath::exp_f32), ("erf", erf_f32, vmath::erf_f32)];
    let mut failed = Vec::new();
    for (name, scalar, slice) in funcs {
        let (mismatches, scalar_s, slice_s) = sweep(scalar, slice);
        let per = |s: f64| s * 1e9 / 2f64.powi(32);
        println!(
            "{name}: {mismatches} of 2^32 values differ; scalar {:.2} ns a value, eight-wide {:.2} ns (one thread's time)",
            per(scalar_s),
            per(slice_s)
        );
        if mismatches > 0 {
            failed.push(name);
        }
    }
    // The range the network gives each: softmax's x - max and GELU's
    // backward -x^2 / 2 for exp, GELU's x / sqrt 2 for erf.
    let ranges: [(&str, Scalar, Slice, f32, f32); 2] =
        [("exp", f32::exp, vmath::exp_f32, -20.0, 0.0), ("erf", erf_f32, vmath::erf_f32, -4.0, 4.0)];
    for (name, scalar, slice, lo, hi) in ranges {
        let xs: Vec<f32> =
            (0..1 << 20).map(|i| lo + (hi - lo) * ((i * 7919) % (1 << 20)) as f32 / (1 << 20) as f32).collect();
        let time = |f: &dyn Fn(&mut [f32])| {
            let mut runs: Vec<f64> = (0..9)
                .map(|_| {
                    let mut v = xs.clone();
                    let t = Instant::now();
                    f(&mut v);
                    t.elapsed().as_secs_f64() * 1e9 / xs.len() as f64
                })
                .collect();
            runs.sort_by(f64::total_cmp);
            runs[4]
        };
        let scalar_ns = time(&|v: &mut [f32]| v.iter_mut().for_each(|x| *x = scalar(*x)));
        let slice_ns = time(&|v: &mut [f32]| slice(v));
        println!(
            "{name} on [{lo}, {hi}]: scalar {scalar_ns:.2} ns a value, eight-wide {slice_ns:.2} ns (medians of 9)"
        );
    }
    if failed.is_empty() { Ok(()) } else { Err(format!("{failed:?} differ from the scalar functions")) }
}

/// Mismatches, and the seconds one thread spent in the scalar and the slice
/// function, over all 2^32 bit patterns split between two threads.
fn sweep(scalar: Scalar, slice: Slice) -> (u64, f64, f64) {
    const BLOCK: u64 = 1 << 16;
    let halves: Vec<(u64, f64, f64)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..2u64)
            .map(|half| {
                s.spawn(move || {
                    let (mut bad, mut t_scalar, mut t_slice) = (0u64, 0f64, 0f64);
                    let mut want = vec![0f32; BLOCK as usize];
                    let mut got = vec![0f32; BLOCK as usize];
                    for block in (half..(1u64 << 32) / BLOCK).step_by(2) {
                        for (i, g) in got.iter_mut().enumerate() {
                            *g = f32::from_bits((block * BLOCK + i as u64) as u32);
                        }
                        let t = Instant::now();
                        for (w, g) in want.iter_mut().zip(&got) {
                            *w = scalar(*g);
                        }
                        t_scalar += t.elapsed().as_secs_f64();
                        let t = Instant::now();
                        slice(&mut got);
                        t_slice += t.elapsed().as_secs_f64();
                        for (i, (w, g)) in want.iter().zip(&got).enumerate() {
                            // NaN in, NaN out: a NaN's payload is not compared.
                            if w.to_bits() != g.to_bits() && !(w.is_nan() && g.is_nan()) {
                                if bad < 10 {
                                    let x = f32::from_bits((block * BLOCK + i as u64) as u32);
                                    println!("  x = {x:e} ({:#010x}): scalar {w:e}, eight-wide {g:e}", x.to_bits());
                                }
                                bad += 1;
                            }
                        }
                    }
                    (bad, t_scalar, t_slice)
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().expect("sweep thread")).collect()
    });
    halves.iter().fold((0, 0.0, 0.0), |a, h| (a.0 + h.0, a.1 + h.1 / 2.0, a.2 + h.2 / 2.0))
}
