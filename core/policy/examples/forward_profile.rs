//! Runs the paper preset's forward pass a few times, for profilers.
//!
//! `cargo run --release -p foldsformer-policy --example forward_profile`

use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use foldsformer_policy::init::init_varmap;
use foldsformer_policy::{Foldsformer, FoldsformerConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cfg = FoldsformerConfig::paper();
    let varmap = init_varmap(&cfg, 0, &Device::Cpu)?;
    let model = Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu))?;
    let x = Tensor::rand(0f32, 1f32, (1, cfg.frames, cfg.img_px, cfg.img_px), &Device::Cpu)?;
    for _ in 0..6 {
        let t = std::time::Instant::now();
        model.forward(&x, false)?;
        println!("forward {:.1} ms", t.elapsed().as_secs_f64() * 1000.0);
    }
    Ok(())
}
