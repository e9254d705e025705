//! The pose-canonical demonstrator (`foldsformer_sim::pose`): poses that
//! give the camera the same picture get the same pixel actions, and end in
//! final states that are the same cloth with its particles relabelled; on
//! the paper's configurations it is the label-based demonstrator, bit for bit.

use foldsformer_sim::pose::CanonicalPose;
use foldsformer_sim::{
    Camera, ClothSpec, Demonstrator, Labelling, PickPlaceConfig, Renderer, Sim, Task, pick_and_place,
};
use nalgebra::{Vector2, Vector3};
mod common;
use common::sim;

struct Run {
    pixels: Vec<[Vector2<f32>; 2]>,
    positions: Vec<Vector3<f32>>,
    mask: Vec<bool>,
}

fn demonstrate(task: Task, spec: &ClothSpec, labelling: Labelling) -> Run {
    let camera = Camera::default();
    let mut s = sim(spec);
    let mut expert = Demonstrator::with_labelling(task, labelling);
    let mut pixels = Vec::new();
    for step in 0..task.steps() {
        let action = expert.action(step, &s).expect("an action");
        let at = |xy: [f32; 2]| camera.pixel_from_world(Vector3::new(xy[0], xy[1], 0.0));
        pixels.push([at(action.pick_m), at(action.place_m)]);
        pick_and_place(&mut s, &action, &PickPlaceConfig::default()).expect("a valid action");
    }
    let mask = Renderer::new(camera).render(s.cloth()).mask;
    Run { pixels, positions: s.cloth().positions.clone(), mask }
}

/// Mean distance (mm) between `b`'s particles and `a`'s, `b`'s relabelled
/// into `a`'s canonical labels: particle (x, y) of `a`'s canonical grid
/// against the particle of `b` that `b`'s canonical labelling calls (x, y).
fn relabelled_mm(spec_a: &ClothSpec, a: &Run, spec_b: &ClothSpec, b: &Run) -> f32 {
    let a_as_b = relabel(spec_a, &a.positions, spec_b);
    a_as_b.iter().zip(&b.positions).map(|(p, q)| (p - q).norm()).sum::<f32>() / a_as_b.len() as f32 * 1000.0
}

/// `a`'s particle positions given to `b`'s labels: the same cloth, lying
/// the same way, with `b`'s labelling.
fn relabel(spec_a: &ClothSpec, positions: &[Vector3<f32>], spec_b: &ClothSpec) -> Vec<Vector3<f32>> {
    let dims = Sim::new(Default::default(), spec_a).unwrap().cloth().grid().unwrap();
    let pa = CanonicalPose::of(&spec_a.shape, spec_a.rotate_deg);
    let pb = CanonicalPose::of(&spec_b.shape, spec_b.rotate_deg);
    let mut out = positions.to_vec();
    for y in 0..dims.ny {
        for x in 0..dims.nx {
            out[pb.particle(dims, x, y)] = positions[pa.particle(dims, x, y)];
        }
    }
    out
}

fn same_picture(task: Task, a: ClothSpec, b: ClothSpec) {
    let camera = Camera::default();
    let pixel = |xy: [f32; 2]| camera.pixel_from_world(Vector3::new(xy[0], xy[1], 0.0));
    // The same states under two labellings get the same pixel actions: `b`'s
    // demonstrator reads `a`'s run, relabelled, at every step.
    let mut sim_a = sim(&a);
    let mut sim_b = sim(&b);
    let mut expert_a = Demonstrator::new(task);
    let mut expert_b = Demonstrator::new(task);
    for step in 0..task.steps() {
        sim_b.set_positions(&relabel(&a, &sim_a.cloth().positions, &b)).unwrap();
        let act_a = expert_a.action(step, &sim_a).unwrap();
        let act_b = expert_b.action(step, &sim_b).unwrap();
        for (what, u, v) in [("pick", act_a.pick_m, act_b.pick_m), ("place", act_a.place_m, act_b.place_m)]
            .map(|(w, u, v)| (w, pixel(u), pixel(v)))
        {
            assert!(
                (u - v).norm() < 0.01,
                "{task} at {} and {} deg, step {step}: {what} at {u} and at {v} px",
                a.rotate_deg,
                b.rotate_deg
            );
        }
        pick_and_place(&mut sim_a, &act_a, &PickPlaceConfig::default()).unwrap();
    }

    // Each folded on its own: the same cloth, relabelled, up to the solver's
    // own asymmetry (it visits constraints in label order, and a fold's free
    // corners amplify that; measured: 1.5 to 7.5 mm, the most on Double Straight,
    // up to 9 % of the mask).
    let ra = demonstrate(task, &a, Labelling::PoseCanonical);
    let rb = demonstrate(task, &b, Labelling::PoseCanonical);
    let mm = relabelled_mm(&a, &ra, &b, &rb);
    let differ = ra.mask.iter().zip(&rb.mask).filter(|(x, y)| x != y).count();
    let inside = ra.mask.iter().filter(|m| **m).count();
    eprintln!(
        "{task} at {} and {} deg: {mm:.3} mm apart relabelled, {differ} of {inside} mask px differ",
        a.rotate_deg, b.rotate_deg
    );
    assert!((ra.pixels[0][0] - rb.pixels[0][0]).norm() < 0.01, "{task}: the first picks differ");
    assert!(mm < 10.0, "{task}: the final states are {mm} mm apart relabelled");
    assert!(differ * 10 < inside, "{task}: {differ} of {inside} final mask pixels differ");

    // The label-based demonstrator tells the two apart: different cloths to it.
    let la = demonstrate(task, &a, Labelling::Particles);
    let lb = demonstrate(task, &b, Labelling::Particles);
    assert!((la.pixels[0][0] - lb.pixels[0][0]).norm() > 20.0, "{task}: the label-based picks coincide");
}

#[test]
fn a_square_at_60_and_at_minus_30_deg_gets_the_same_fold() {
    same_picture(Task::DoubleTriangle, ClothSpec::square(50).rotated(60.0), ClothSpec::square(50).rotated(-30.0));
    same_picture(Task::CornersEdgesInward, ClothSpec::square(53).rotated(60.0), ClothSpec::square(53).rotated(-30.0));
}

#[test]
fn a_square_at_90_and_at_0_deg_and_a_rectangle_at_200_and_20_get_the_same_fold() {
    same_picture(Task::AllCornersInward, ClothSpec::square(52).rotated(90.0), ClothSpec::square(52).rotated(0.0));
    same_picture(Task::DoubleStraight, ClothSpec::rect(55, 44).rotated(200.0), ClothSpec::rect(55, 44).rotated(20.0));
}

/// Inside the window (every paper configuration: 0, 30, 45, 60 deg) the
/// canonical labels are the particles' own.
#[test]
fn on_the_papers_configurations_it_is_the_label_based_demonstrator() {
    for (task, spec) in [
        (Task::DoubleTriangle, ClothSpec::square(50).rotated(60.0)),
        (Task::DoubleStraight, ClothSpec::rect(59, 51).rotated(45.0)),
        (Task::AllCornersInward, ClothSpec::square(55).rotated(0.0)),
        (Task::CornersEdgesInward, ClothSpec::square(57).rotated(30.0)),
        (Task::TshirtFold, Task::TshirtFold.demo_cloth().rotated(351.0)),
    ] {
        let canonical = demonstrate(task, &spec, Labelling::PoseCanonical);
        let labels = demonstrate(task, &spec, Labelling::Particles);
        assert_eq!(canonical.positions, labels.positions, "{task} at {} deg", spec.rotate_deg);
    }
}
