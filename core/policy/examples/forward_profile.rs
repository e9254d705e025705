//! Runs the paper preset's forward pass a few times, for profilers.
//!
//! `cargo run --release -p foldsformer-policy --example forward_profile [-- step]`

use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use foldsformer_policy::init::init_varmap;
use foldsformer_policy::{Foldsformer, FoldsformerConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cfg = FoldsformerConfig::paper();
    let varmap = init_varmap(&cfg, 0, &Device::Cpu)?;
    let model = Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu))?;
    let x = Tensor::rand(0f32, 1f32, (1, cfg.frames, cfg.img_px, cfg.img_px), &Device::Cpu)?;
    // `-- step`: the closed-loop step alone (the sub-goals encoded once).
    let step = std::env::args().any(|a| a == "step");
    let goals = model.encode_goals(&x.narrow(1, 1, cfg.frames - 1)?, false)?;
    let obs = x.narrow(1, 0, 1)?;
    for _ in 0..if step { 30 } else { 6 } {
        let t = std::time::Instant::now();
        if step {
            model.forward_encoded(&obs, &goals, false)?;
        } else {
            model.forward(&x, false)?;
        }
        println!("{} {:.1} ms", if step { "step" } else { "forward" }, t.elapsed().as_secs_f64() * 1000.0);
    }
    Ok(())
}
