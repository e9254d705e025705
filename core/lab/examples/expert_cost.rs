//! Times the scripted demonstrator of a task on one configuration, step by
//! step: frames simulated, settled or not, wall time.
//!
//! `cargo run --release -p foldsformer-lab --example expert_cost -- TASK N ROTATE_DEG`

use foldsformer_sim::{ClothShape, ClothSpec, Demonstrator, PickPlaceConfig, Sim, SimConfig, Task, pick_and_place};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let task: Task = args.get(1).map(String::as_str).unwrap_or("double-triangle").parse()?;
    let n: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(55);
    let deg: f32 = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    let mut spec = task.demo_cloth();
    spec.shape = match spec.shape {
        ClothShape::Square { .. } => ClothShape::Square { n },
        ClothShape::Rect { .. } => ClothShape::Rect { nx: n, ny: n * 4 / 5 },
        other => other,
    };
    let spec = ClothSpec { rotate_deg: deg, ..spec };
    let mut sim = Sim::new(SimConfig::default(), &spec)?;
    let mut expert = Demonstrator::new(task);
    for step in 0..task.steps() {
        let action = expert.action(step, &sim)?;
        let t = std::time::Instant::now();
        let r = pick_and_place(&mut sim, &action, &PickPlaceConfig::default())?;
        println!(
            "step {step}: {} frames (settle {}, settled {}), {:.0} ms, {} moving faster than 2 cm/s, {} faster than 5 cm/s",
            r.frames,
            r.settle_frames,
            r.settled,
            t.elapsed().as_secs_f64() * 1000.0,
            sim.moving_faster_than(0.02),
            sim.moving_faster_than(0.05)
        );
    }
    Ok(())
}
