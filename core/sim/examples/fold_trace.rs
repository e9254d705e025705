//! Traces one fold of a SIDE x SIDE square (default 55) frame by frame (corner 0 onto corner
//! FOLD_TO, default 3): the corner, the picker, sleeping particles, the
//! worst stretch; writes PNG snapshots, a height map and the particles
//! still moving at the end. SIM_CONFIG may hold a JSON `SimConfig` override;
//! PICK_CONFIG a JSON `PickPlaceConfig`; QUIET=1 skips the per-frame
//! tracing (for timing).
//!
//! `SIM_CONFIG='{"substeps":16}' FOLD_TO=1 cargo run --release -p foldsformer-sim --example fold_trace -- OUT_DIR`

use foldsformer_sim::{
    Camera, ClothSpec, PickPlace, PickPlaceConfig, Renderer, Sim, SimConfig, keypoints, pick_and_place_with,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "fold_trace".to_string());
    std::fs::create_dir_all(&out)?;
    let config: SimConfig = match std::env::var("SIM_CONFIG") {
        Ok(json) => serde_json::from_str(&json)?,
        Err(_) => SimConfig::default(),
    };
    let side: usize = std::env::var("SIDE").ok().and_then(|v| v.parse().ok()).unwrap_or(55);
    let mut sim = Sim::new(config, &ClothSpec::square(side))?;
    let kp = keypoints::grid_keypoints(sim.cloth()).ok_or("grid")?;
    let to: usize = std::env::var("FOLD_TO").ok().and_then(|v| v.parse().ok()).unwrap_or(3);
    let action = PickPlace::new(kp[0].xy(), kp[to].xy());
    let mut renderer = Renderer::new(Camera::default());
    let mut f = 0;
    let quiet = std::env::var("QUIET").is_ok();
    let started = std::time::Instant::now();
    let mut last = started;
    let mut phase_ms = [0.0f64; 2];
    let pick_config: PickPlaceConfig = match std::env::var("PICK_CONFIG") {
        Ok(json) => serde_json::from_str(&json)?,
        Err(_) => PickPlaceConfig::default(),
    };
    let report = pick_and_place_with(&mut sim, &action, &pick_config, |sim, picker| {
        f += 1;
        let now = std::time::Instant::now();
        phase_ms[picker.holding as usize] += (now - last).as_secs_f64() * 1000.0;
        last = now;
        if quiet {
            return;
        }
        if f % 10 == 0 || (f > 90 && f < 130) {
            let stretch = sim
                .cloth()
                .constraints()
                .iter()
                .filter(|c| c.kind == foldsformer_sim::topology::ConstraintKind::Stretch)
                .map(|c| (sim.cloth().positions[c.i as usize] - sim.cloth().positions[c.j as usize]).norm() / c.rest_m)
                .fold(0.0f32, f32::max);
            let zmax = sim.cloth().positions.iter().map(|p| p.z).fold(0.0f32, f32::max);
            println!(
                "frame {f:4} corner {:+.4} {:+.4} {:.4} picker {:+.3} {:+.3} {:.3} holding {} asleep {:5} max_stretch {stretch:.3} zmax {zmax:.4}",
                sim.cloth().positions[0].x,
                sim.cloth().positions[0].y,
                sim.cloth().positions[0].z,
                picker.picker_m.x,
                picker.picker_m.y,
                picker.picker_m.z,
                picker.holding,
                sim.sleeping()
            );
        }
        if std::env::var("DEBUG_FRAME").ok().and_then(|v| v.parse::<usize>().ok()) == Some(f) {
            let c = sim.cloth();
            let p0 = c.positions[0];
            for (k, p) in c.positions.iter().enumerate() {
                let d = (p - p0).norm();
                let rest = (c.rest_xy()[k] - c.rest_xy()[0]).norm();
                if k != 0 && d < 0.0125 {
                    println!("  near corner: ({}, {}) dist {:.4} rest {:.4} z {:.4}", k % side, k / side, d, rest, p.z);
                }
            }
            for con in c.constraints().iter().filter(|con| con.i == 0 || con.j == 0) {
                let l = (c.positions[con.i as usize] - c.positions[con.j as usize]).norm();
                println!("  constraint {:?} {}-{} len {:.4} rest {:.4}", con.kind, con.i, con.j, l, con.rest_m);
            }
        }
        if f % 40 == 0 {
            let frame = renderer.render(sim.cloth());
            let _ = image::RgbImage::from_raw(224, 224, frame.rgb).map(|im| im.save(format!("{out}/f{f:04}.png")));
        }
    })?;
    println!("wall {:.1} ms (with tracing)", started.elapsed().as_secs_f64() * 1000.0);
    println!("held {:.1} ms, released {:.1} ms", phase_ms[1], phase_ms[0]);
    println!("{report:?} {:?}", sim.stats());
    let mut worst: Vec<(f32, u32, u32)> = sim
        .cloth()
        .constraints()
        .iter()
        .filter(|c| c.kind == foldsformer_sim::topology::ConstraintKind::Stretch)
        .map(|c| {
            ((sim.cloth().positions[c.i as usize] - sim.cloth().positions[c.j as usize]).norm() / c.rest_m, c.i, c.j)
        })
        .collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(r, i, j) in worst.iter().take(8) {
        let (pi, pj) = (sim.cloth().positions[i as usize], sim.cloth().positions[j as usize]);
        println!(
            "  stretch {r:.3} ({}, {}) z {:.4} - ({}, {}) z {:.4}",
            i as usize % side,
            i as usize / side,
            pi.z,
            j as usize % side,
            j as usize / side,
            pj.z
        );
    }
    // Height of each particle, by grid cell, as a 55 x 55 image (x8), 0..30 mm.
    let z: Vec<u8> = sim.cloth().positions.iter().map(|p| ((p.z / 0.03).clamp(0.0, 1.0) * 255.0) as u8).collect();
    if let Some(im) = image::GrayImage::from_raw(side as u32, side as u32, z) {
        image::imageops::resize(&im, 8 * side as u32, 8 * side as u32, image::imageops::FilterType::Nearest)
            .save(format!("{out}/height.png"))?;
    }
    for _ in 0..3 {
        let before = sim.cloth().positions.clone();
        sim.step_frame(None);
        let mut moved: Vec<(f32, usize)> = sim
            .cloth()
            .positions
            .iter()
            .zip(&before)
            .enumerate()
            .map(|(k, (a, b))| ((a - b).norm() * 100.0, k))
            .collect();
        moved.sort_by(|a, b| b.0.total_cmp(&a.0));
        println!("fast (>0.02 m/s): {}", moved.iter().filter(|m| m.0 > 0.02).count());
        for &(speed, k) in moved.iter().take(6) {
            let p = sim.cloth().positions[k];
            println!(
                "  speed {speed:.4} m/s particle ({}, {}) at {:.4} {:.4} {:.4}",
                k % side,
                k / side,
                p.x,
                p.y,
                p.z
            );
        }
    }
    let frame = renderer.render(sim.cloth());
    if let Some(im) = image::RgbImage::from_raw(224, 224, frame.rgb) {
        im.save(format!("{out}/final.png"))?;
    }
    Ok(())
}
