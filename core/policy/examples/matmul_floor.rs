//! Times one 2048 x 2048 x 2048 matrix product on candle's CPU backend and
//! prints its rate: the matrix-product floor of docs/BENCHMARKS.md (the
//! paper preset's forward pass needs 26.1 GFLOP, so its floor is that over
//! this rate). Medians of 9 runs after one warm-up.
//!
//! `cargo run --release -p foldsformer-policy --example matmul_floor`

use std::time::Instant;

use candle_core::{Device, Tensor};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    const N: usize = 2048;
    const PAPER_FORWARD_GFLOP: f64 = 26.1;
    let a = Tensor::rand(0f32, 1f32, (N, N), &Device::Cpu)?;
    let b = Tensor::rand(0f32, 1f32, (N, N), &Device::Cpu)?;
    a.matmul(&b)?;
    let mut ms: Vec<f64> = (0..9)
        .map(|_| {
            let t = Instant::now();
            a.matmul(&b).map(|_| t.elapsed().as_secs_f64() * 1000.0)
        })
        .collect::<Result<_, _>>()?;
    ms.sort_by(f64::total_cmp);
    let median = ms[ms.len() / 2];
    let gflops = 2.0 * (N * N * N) as f64 / median / 1e6;
    println!(
        "{N} x {N} product: {median:.1} ms, {gflops:.0} GFLOP/s on {} threads; paper forward floor {:.0} ms",
        candle_core::utils::get_num_threads(),
        PAPER_FORWARD_GFLOP / gflops * 1000.0
    );
    Ok(())
}
