//! `foldsformer sim capture`: a synthetic real capture, for trying `act`
//! and `serve` without a camera, and for their tests.

use std::path::Path;

use anyhow::{Context, Result, bail};
use foldsformer_lab::{SensorNoise, Setup};
use foldsformer_record::capture::{Calibration, DepthImage};
use foldsformer_sim::{ClothShape, ClothSpec, Demonstrator, Intrinsics, Pinhole, Task};
use nalgebra::Point3;
use serde::Serialize;

/// The scene and the camera of a synthetic capture.
#[derive(Debug, Clone, clap::Args)]
pub struct ShotArgs {
    /// The task whose expert folds the cloth first, and whose next action truth.json gives.
    #[arg(long, default_value = "all-corners-inward")]
    pub task: Task,
    /// The cloth [default: the task's demonstration cloth].
    #[arg(long)]
    pub cloth: Option<ClothShape>,
    /// Rotation of the cloth about the vertical axis (deg).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub rotate_deg: f32,
    /// Folds of the task's expert before the capture.
    #[arg(long, default_value_t = 0)]
    pub steps: usize,
    /// The camera's height above the table (m).
    #[arg(long, default_value_t = 0.8)]
    pub height_m: f64,
    /// The camera's tilt from looking straight down (deg).
    #[arg(long, default_value_t = 8.0)]
    pub tilt_deg: f64,
    /// The direction it is tilted towards, about the vertical from the table's x axis (deg).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub tilt_towards_deg: f64,
    /// Depth noise, one standard deviation (mm).
    #[arg(long, default_value_t = 2.0)]
    pub noise_mm: f64,
    /// Pixels without a reading (per cent), in 2 x 2 clusters.
    #[arg(long, default_value_t = 3.0)]
    pub holes_percent: f64,
    /// Seed of the noise and holes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// What to capture: the scene and the camera's intrinsics.
#[derive(Debug, Clone)]
pub struct Shot {
    pub args: ShotArgs,
    pub intrinsics: Intrinsics,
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
    for (what, v, lo, hi) in
        [("--height-m", shot.args.height_m, 0.2, 3.0), ("--tilt-deg", shot.args.tilt_deg, 0.0, 60.0)]
    {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            bail!("{what} {v}: give a value from {lo} to {hi}");
        }
    }
    let (t, a) = (shot.args.tilt_deg.to_radians(), shot.args.tilt_towards_deg.to_radians());
    let back = shot.args.height_m * t.tan();
    let eye = Point3::new(-back * a.cos(), -back * a.sin(), shot.args.height_m);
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
    let noise_ok = shot.args.noise_mm.is_finite() && shot.args.noise_mm >= 0.0;
    if !noise_ok || !(0.0..=50.0).contains(&shot.args.holes_percent) {
        bail!(
            "--noise-mm {} --holes-percent {}: give noise of 0 mm or more and 0 to 50 % holes",
            shot.args.noise_mm,
            shot.args.holes_percent
        );
    }
    let setup = Setup::default();
    let shape = shot.args.cloth.unwrap_or_else(|| shot.args.task.demo_cloth().shape);
    if !shot.args.task.accepts(&shape) {
        bail!("--cloth {shape}: {} folds {:?} cloths", shot.args.task, shot.args.task.cloth_kind());
    }
    if shot.args.steps > shot.args.task.steps() {
        bail!("--steps {}: {} has {} steps", shot.args.steps, shot.args.task, shot.args.task.steps());
    }
    let spec = ClothSpec::new(shape).rotated(shot.args.rotate_deg);
    let mut scene = foldsformer_lab::Scene::new(&setup.sim, &spec, setup.camera)?;
    let mut expert = Demonstrator::new(shot.args.task);
    for k in 0..shot.args.steps {
        let action = expert.action(k, scene.sim())?;
        scene.step(scene.act_on_table(action), &setup.pick, |_, _| {})?;
    }
    let next = if shot.args.steps < shot.args.task.steps() {
        Some(expert.action(shot.args.steps, scene.sim())?)
    } else {
        None
    };
    let camera = camera_of(shot)?;
    let mut frame = camera.render(scene.sim().cloth());
    let k = shot.intrinsics;
    SensorNoise { noise_m: shot.args.noise_mm / 1000.0, holes: shot.args.holes_percent / 100.0, seed: shot.args.seed }
        .apply(&mut frame.depth_m, k.width_px as usize);
    let depth = DepthImage { width_px: k.width_px, height_px: k.height_px, depth_m: frame.depth_m };
    Ok(Made { depth, mask: frame.mask, camera, cloth: shape, next })
}

pub fn write(shot: &Shot, out: &Path) -> Result<()> {
    let Made { depth, mask, camera, cloth: shape, next } = make(shot)?;
    let k = shot.intrinsics;
    std::fs::create_dir_all(out).with_context(|| format!("--out {}", out.display()))?;
    foldsformer_record::capture::write_depth_png_mm(&out.join("depth.png"), &depth)?;
    foldsformer_record::capture::write_depth_npy(&out.join("depth.npy"), &depth)?;
    foldsformer_record::capture::write_mask_png(&out.join("mask.png"), k.width_px, k.height_px, &mask)?;
    colour_image(&mask, k.width_px, k.height_px, shot.args.seed)
        .save(out.join("colour.png"))
        .with_context(|| format!("--out {}", out.display()))?;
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
        task: shot.args.task.name().into(),
        cloth: shape.to_string(),
        rotate_deg: shot.args.rotate_deg,
        steps_done: shot.args.steps,
        world_from_camera,
        expert_pick_m: next.map(|a| a.pick_m),
        expert_place_m: next.map(|a| a.place_m),
        noise_mm: shot.args.noise_mm,
        holes_percent: shot.args.holes_percent,
    };
    std::fs::write(out.join("truth.json"), serde_json::to_string_pretty(&truth)? + "\n")
        .with_context(|| format!("--out {}", out.display()))?;
    say!(
        "{}: {} on {shape} rotated {} deg after {} expert folds, seen from {:.2} m tilted {:.1} deg ({} x {} px): \
         depth.png, depth.npy, mask.png, colour.png, calibration.json, truth.json",
        out.display(),
        shot.args.task,
        shot.args.rotate_deg,
        shot.args.steps,
        shot.args.height_m,
        shot.args.tilt_deg,
        k.width_px,
        k.height_px
    );
    Ok(())
}

/// A colour image aligned to the depth: a blue cloth on a beige table,
/// each pixel a little noisy (for `act --colour`).
fn colour_image(mask: &[bool], width_px: u32, height_px: u32, seed: u64) -> image::RgbImage {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut noise = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) % 21) as i32 - 10
    };
    image::RgbImage::from_fn(width_px, height_px, |u, v| {
        let base = if mask[(v * width_px + u) as usize] { [60, 110, 190] } else { [214, 208, 196] };
        image::Rgb(base.map(|c: i32| (c + noise()).clamp(0, 255) as u8))
    })
}
