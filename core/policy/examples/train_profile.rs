//! Runs training steps of a preset (forward, BCE on both heads, backward,
//! Adam) and prints where each one's time went, for profilers and for
//! docs/BENCHMARKS.md#against-pytorch.
//!
//! `cargo run --release -p foldsformer-policy --example train_profile [-- paper] [-- BATCH]`

use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use foldsformer_policy::init::init_varmap;
use foldsformer_policy::train::OptimizerConfig;
use foldsformer_policy::train::adam::{Adam, bce_with_logits};
use foldsformer_policy::{Foldsformer, FoldsformerConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let paper = args.iter().any(|a| a == "paper");
    let cfg = if paper { FoldsformerConfig::paper() } else { FoldsformerConfig::cpu() };
    let batch: usize = args.iter().filter_map(|a| a.parse().ok()).next().unwrap_or(if paper { 4 } else { 8 });
    let dev = Device::Cpu;
    let varmap = init_varmap(&cfg, 0, &dev)?;
    let model = Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &dev))?;
    let n = cfg.img_px;
    let x = Tensor::rand(0f32, 1f32, (batch, cfg.frames, n, n), &dev)?;
    let target = Tensor::rand(0f32, 1f32, (batch, 1, n, n), &dev)?;
    let vars = varmap.all_vars().into_iter().enumerate().map(|(k, v)| (k.to_string(), v)).collect();
    let mut opt = Adam::new(OptimizerConfig::default(), vars)?;
    for _ in 0..6 {
        let t0 = Instant::now();
        let out = model.forward(&x, false)?;
        let t1 = Instant::now();
        let loss = (bce_with_logits(&out.pick_logits, &target)? + bce_with_logits(&out.place_logits, &target)?)?;
        let t2 = Instant::now();
        let grads = loss.backward()?;
        let t3 = Instant::now();
        opt.update(&grads)?;
        let t4 = Instant::now();
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1000.0;
        println!(
            "step {:.0} ms: forward {:.0}, loss {:.0}, backward {:.0}, adam {:.0}",
            ms(t0, t4),
            ms(t0, t1),
            ms(t1, t2),
            ms(t2, t3),
            ms(t3, t4)
        );
    }
    Ok(())
}
