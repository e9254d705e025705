//! A real depth camera's capture, rectified into the network's view, gives
//! the policy's pick and place where the simulator's ideal camera gives them.
//!
//! The scene is the simulator's: a cloth of the protocol on the table,
//! seen by a RealSense-like camera (640 x 480, fx about 615 px, 0.7 to 0.9
//! m up, tilted 5 to 10 degrees, 2 mm of depth noise, a few per cent of
//! pixels without a reading) and by the simulator's own top-down camera.
//! The shipped model picks from both; the capture's pick and place, mapped
//! back onto the table, must lie within 10 mm of the ideal camera's.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use foldsformer_lab::policies::Learned;
use foldsformer_lab::{Capture, CaptureConfig, Demonstration, Observation, SensorNoise, Setup, rectify};
use foldsformer_sim::{ClothShape, ClothSpec, Intrinsics, Pinhole, Sim, Task};
use nalgebra::{Point3, Vector2};
use rand::{Rng, SeedableRng};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One pose of the test: the cloth and the camera.
#[derive(Debug, Clone, Copy)]
struct Pose {
    task: Task,
    cloth: ClothShape,
    rotate_deg: f32,
    height_m: f64,
    tilt_deg: f64,
    tilt_towards_deg: f64,
}

/// 28 poses: the four folding tasks, cloths of the protocol turned within
/// its window, cameras at 0.7 to 0.9 m tilted 5 to 10 degrees every way.
fn poses() -> Vec<Pose> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(26);
    let tasks = [Task::DoubleTriangle, Task::DoubleStraight, Task::AllCornersInward, Task::CornersEdgesInward];
    (0..28)
        .map(|k| {
            let task = tasks[k % 4];
            let n = rng.random_range(50..=58);
            let cloth = if task == Task::DoubleStraight && k % 8 == 1 {
                ClothShape::Rect { nx: n, ny: n - 14 }
            } else {
                ClothShape::Square { n }
            };
            Pose {
                task,
                cloth,
                rotate_deg: rng.random_range(0.0..60.0),
                height_m: rng.random_range(0.7..0.9),
                tilt_deg: rng.random_range(5.0..10.0),
                tilt_towards_deg: k as f64 * 360.0 / 28.0,
            }
        })
        .collect()
}

/// Where the policy picks and places on the table (m) from the ideal
/// camera's view of `cloth` moved by `shift_m`, moved back.
fn ideal_answer(
    policy: &mut Learned,
    demo: &Demonstration,
    setup: &Setup,
    cloth: &foldsformer_sim::Cloth,
    shift_m: [f32; 2],
) -> anyhow::Result<[Vector2<f64>; 2]> {
    let mut moved = cloth.clone();
    moved.positions.iter_mut().for_each(|p| {
        p.x += shift_m[0];
        p.y += shift_m[1];
    });
    let frame = foldsformer_sim::Renderer::new(setup.camera).render(&moved);
    let obs = Observation { depth_m: &frame.depth_m, mask: &frame.mask, width_px: frame.width_px };
    let d = policy.decide(0, &obs, demo)?;
    let on_table = |px: [f32; 2]| -> anyhow::Result<Vector2<f64>> {
        let p = setup.camera.world_from_pixel_depth(Vector2::new(px[0], px[1]), &frame.depth_m)?;
        Ok(Vector2::new((p.x - shift_m[0]) as f64, (p.y - shift_m[1]) as f64))
    };
    Ok([on_table(d.pick_px)?, on_table(d.place_px)?])
}

/// Nudges of half a millimetre: a pose where they move the ideal camera's
/// own answer by more than 5 mm is one where the policy is at a tie between
/// two picks, and no camera can hold it to 10 mm.
const NUDGES_M: [[f32; 2]; 4] = [[0.0005, 0.0], [-0.0005, 0.0], [0.0, 0.0005], [0.0, -0.0005]];

#[test]
fn a_realsense_capture_gives_the_ideal_cameras_pick_and_place_within_10_mm() -> anyhow::Result<()> {
    let (model, _) = foldsformer_record::checkpoint::load_model(&root().join("demos/model"))?;
    let mut policy = Learned::new(Arc::new(model), "demos/model");
    let setup = Setup::default();
    let cfg = CaptureConfig::default();
    let (mut held, mut over, mut ties) = (Vec::new(), Vec::new(), Vec::new());
    for (k, pose) in poses().iter().enumerate() {
        let demo: Demonstration = foldsformer_record::read_demo(&root().join("demos").join(pose.task.name()))?;
        let spec = ClothSpec::new(pose.cloth).rotated(pose.rotate_deg);
        let sim = Sim::new(setup.sim.clone(), &spec)?;
        let want = ideal_answer(&mut policy, &demo, &setup, sim.cloth(), [0.0, 0.0])?;
        let mut nudged = Vec::new();
        for shift in NUDGES_M {
            nudged.push(ideal_answer(&mut policy, &demo, &setup, sim.cloth(), shift)?);
        }
        let moves_mm =
            nudged.iter().map(|a| (a[0] - want[0]).norm().max((a[1] - want[1]).norm()) * 1000.0).fold(0.0, f64::max);

        // The RealSense: tilted towards `tilt_towards_deg`, looking at a point near the cloth.
        let (t, a) = (pose.tilt_deg.to_radians(), pose.tilt_towards_deg.to_radians());
        let target = Point3::new(0.02 * a.sin(), -0.02 * a.cos(), 0.0);
        let back = pose.height_m * t.tan();
        let eye = Point3::new(target.x - back * a.cos(), target.y - back * a.sin(), pose.height_m);
        let intrinsics = Intrinsics { fx: 612.0 + k as f64, fy: 614.0 + k as f64, ..Intrinsics::realsense_640x480() };
        let camera = Pinhole::looking_at(intrinsics, eye, target)?;
        let mut shot = camera.render(sim.cloth());
        SensorNoise { seed: k as u64, ..SensorNoise::default() }.apply(&mut shot.depth_m, 640);
        let capture = Capture { intrinsics, depth_m: &shot.depth_m, mask: &shot.mask };
        let view = rectify(&capture, None, setup.camera, &cfg)?;
        let obs = Observation { depth_m: &view.depth_m, mask: &view.mask, width_px: view.camera.width_px };
        let got = policy.decide(0, &obs, &demo)?;
        let on_table = |px: [f32; 2]| {
            let p = view.point(px).camera_m;
            let w = camera.world_from_camera * Point3::new(p[0], p[1], p[2]);
            Vector2::new(w.x, w.y)
        };
        let got = [on_table(got.pick_px), on_table(got.place_px)];
        let off_mm = |want: &[Vector2<f64>; 2]| (got[0] - want[0]).norm().max((got[1] - want[1]).norm()) * 1000.0;
        let line = format!(
            "pose {k:2}: {} {} rotated {:.0} deg, camera {:.2} m tilted {:.1} deg towards {:.0} deg: {:.1} mm \
             from the ideal camera's pick and place (nudges move those {moves_mm:.1} mm)",
            pose.task,
            pose.cloth,
            pose.rotate_deg,
            pose.height_m,
            pose.tilt_deg,
            pose.tilt_towards_deg,
            off_mm(&want)
        );
        println!("{line}");
        if moves_mm > 5.0 {
            // A tie: the capture must still give one of the nudged ideal answers.
            let nearest = nudged.iter().chain([&want]).map(off_mm).fold(f64::INFINITY, f64::min);
            if nearest > 10.0 {
                over.push(format!("{line}; {nearest:.1} mm from the nearest nudged answer"));
            }
            ties.push(line);
        } else if off_mm(&want) > 10.0 {
            over.push(line);
        } else {
            held.push(off_mm(&want));
        }
    }
    assert!(over.is_empty(), "poses over 10 mm:\n{}", over.join("\n"));
    assert!(
        held.len() >= 20,
        "only {} poses where the ideal camera's answer is stable; the ties:\n{}",
        held.len(),
        ties.join("\n")
    );
    held.sort_by(f64::total_cmp);
    println!(
        "{} poses within 10 mm, median {:.1} mm, worst {:.1} mm; {} ties",
        held.len(),
        held[held.len() / 2],
        held[held.len() - 1],
        ties.len()
    );
    Ok(())
}
