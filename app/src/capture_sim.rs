//! `foldsformer sim capture`: a synthetic real capture, for trying `act`
//! and `serve` without a camera, and for their tests.

use std::path::Path;

use anyhow::{Context, Result, bail};
use foldsformer_lab::{SensorNoise, Setup};
use foldsformer_record::capture::{Calibration, DepthImage};
use foldsformer_sim::{ClothShape, ClothSpec, Demonstrator, Intrinsics, Pinhole, Task};
use nalgebra::Point3;
use serde::Serialize;

/// What to capture.
#[derive(Debug, Clone)]
pub struct Shot {
    pub task: Task,
    pub cloth: Option<ClothShape>,
    pub rotate_deg: f32,
    pub steps: usize,
    pub height_m: f64,
    pub tilt_deg: f64,
    pub tilt_towards_deg: f64,
    pub intrinsics: Intrinsics,
    pub noise_mm: f64,
    pub holes_percent: f64,
    pub seed: u64,
}

/// What `truth.json` holds: how the capture was made and what the expert does next.
#[derive(Debug, Serialize)]
struct Truth {
    task: String,
    cloth: String,
    rotate_deg: f32,
    steps_done: usize,
    /// The camera's pose in the table's frame (the simulator's world), 4 x 4 row-major.
    world_from_camera: [[f64; 4]; 4],
    /// The expert's next pick and place on the table (m, world), if the task has a next step.
    expert_pick_m: Option<[f32; 2]>,
    expert_place_m: Option<[f32; 2]>,
    noise_mm: f64,
    holes_percent: f64,
}

/// The camera of `shot`: `height_m` above the table, tilted, looking at the cloth's centre.
pub fn camera_of(shot: &Shot) -> Result<Pinhole> {
    for (what, v, lo, hi) in [("--height-m", shot.height_m, 0.2, 3.0), ("--tilt-deg", shot.tilt_deg, 0.0, 60.0)] {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            bail!("{what} {v}: give a value from {lo} to {hi}");
        }
    }
    let (t, a) = (shot.tilt_deg.to_radians(), shot.tilt_towards_deg.to_radians());
    let back = shot.height_m * t.tan();
    let eye = Point3::new(-back * a.cos(), -back * a.sin(), shot.height_m);
    Ok(Pinhole::looking_at(shot.intrinsics, eye, Point3::origin())?)
}

/// A synthetic capture made.
pub struct Made {
    pub depth: DepthImage,
    pub mask: Vec<bool>,
    pub camera: Pinhole,
    pub cloth: ClothShape,
    /// The expert's next action, where the task has one.
    pub next: Option<foldsformer_sim::PickPlace>,
}

/// Makes the capture of `shot`.
pub fn make(shot: &Shot) -> Result<Made> {
    if !(shot.noise_mm.is_finite() && shot.noise_mm >= 0.0) || !(0.0..=50.0).contains(&shot.holes_percent) {
        bail!(
            "--noise-mm {} --holes-percent {}: give noise of 0 mm or more and 0 to 50 % holes",
            shot.noise_mm,
            shot.holes_percent
        );
    }
    let setup = Setup::default();
    let shape = shot.cloth.unwrap_or_else(|| shot.task.demo_cloth().shape);
    if !shot.task.accepts(&shape) {
        bail!("--cloth {shape}: {} folds {:?} cloths", shot.task, shot.task.cloth_kind());
    }
    if shot.steps > shot.task.steps() {
        bail!("--steps {}: {} has {} steps", shot.steps, shot.task, shot.task.steps());
    }
    let spec = ClothSpec::new(shape).rotated(shot.rotate_deg);
    let mut scene = foldsformer_lab::Scene::new(&setup.sim, &spec, setup.camera)?;
    let mut expert = Demonstrator::new(shot.task);
    for k in 0..shot.steps {
        let action = expert.action(k, scene.sim())?;
        scene.step(scene.act_on_table(action), &setup.pick, |_, _| {})?;
    }
    let next = if shot.steps < shot.task.steps() { Some(expert.action(shot.steps, scene.sim())?) } else { None };
    let camera = camera_of(shot)?;
    let mut frame = camera.render(scene.sim().cloth());
    let k = shot.intrinsics;
    SensorNoise { noise_m: shot.noise_mm / 1000.0, holes: shot.holes_percent / 100.0, seed: shot.seed }
        .apply(&mut frame.depth_m, k.width_px as usize);
    let depth = DepthImage { width_px: k.width_px, height_px: k.height_px, depth_m: frame.depth_m };
    Ok(Made { depth, mask: frame.mask, camera, cloth: shape, next })
}

pub fn write(shot: &Shot, out: &Path) -> Result<()> {
    let Made { depth, mask, camera, cloth: shape, next } = make(shot)?;
    let k = shot.intrinsics;
    std::fs::create_dir_all(out).with_context(|| format!("--out {}", out.display()))?;
    foldsformer_record::capture::write_depth_png_mm(&out.join("depth.png"), &depth)?;
    write_npy_f32(&out.join("depth.npy"), &depth)?;
    foldsformer_record::capture::write_mask_png(&out.join("mask.png"), k.width_px, k.height_px, &mask)?;
    let world_from_camera = foldsformer_lab::capture::rows_of(&camera.world_from_camera);
    let calibration = Calibration {
        width: k.width_px,
        height: k.height_px,
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        depth_scale_m: Some(0.001),
        table_plane: None,
        base_from_camera: Some(world_from_camera),
    };
    foldsformer_record::capture::write_calibration(&out.join("calibration.json"), &calibration)?;
    let truth = Truth {
        task: shot.task.name().into(),
        cloth: shape.to_string(),
        rotate_deg: shot.rotate_deg,
        steps_done: shot.steps,
        world_from_camera,
        expert_pick_m: next.map(|a| a.pick_m),
        expert_place_m: next.map(|a| a.place_m),
        noise_mm: shot.noise_mm,
        holes_percent: shot.holes_percent,
    };
    std::fs::write(out.join("truth.json"), serde_json::to_string_pretty(&truth)? + "\n")
        .with_context(|| format!("--out {}", out.display()))?;
    say!(
        "{}: {} on {shape} rotated {} deg after {} expert folds, seen from {:.2} m tilted {:.1} deg ({} x {} px): \
         depth.png, depth.npy, mask.png, calibration.json, truth.json",
        out.display(),
        shot.task,
        shot.rotate_deg,
        shot.steps,
        shot.height_m,
        shot.tilt_deg,
        k.width_px,
        k.height_px
    );
    Ok(())
}

/// A float32 .npy (NumPy format 1.0) of the depth in metres.
fn write_npy_f32(path: &Path, depth: &DepthImage) -> Result<()> {
    let mut header =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}), }}", depth.height_px, depth.width_px);
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(depth.depth_m.iter().flat_map(|d| d.to_le_bytes()));
    std::fs::write(path, bytes).with_context(|| format!("{}", path.display()))
}
