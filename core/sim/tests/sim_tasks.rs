//! The tasks' scripted demonstrators (SPEC section 5 and our garment
//! tasks), run with exact keypoint picks on paper-size cloths, end in the
//! shapes a person expects:
//!
//! * Double Triangle: a quarter of the flat area left covered, more than two
//!   layers where both folds overlap.
//! * Double Straight: a quarter of the area, folded in half twice.
//! * All Corners Inward: a diamond covering about half the flat area, every
//!   corner within 3 cm of the centre (90 % of the way there).
//! * Corners Edges Inward: each corner near where it was put (on average
//!   within 2.5 cm, none beyond 3 cm), area well under the flat one.
//! * T-shirt: sleeves in, then hem to shoulders: about half the flat area.
//! * Shorts: folded in half, then a hem corner up: about half the flat area
//!   (measured 0.48 to 0.51).

use foldsformer_sim::{ClothSpec, Demonstrator, PickPlace, PickPlaceConfig, Sim, Task, pick_and_place};
mod common;
use common::{area_ratio, flat_area_px, keypoint, max_height_m, sim};
use nalgebra::Vector2;

/// Two layers of cloth on the table: rest height plus one contact distance.
const TWO_LAYERS_M: f32 = 0.005 + 0.01125;

/// Runs the task's demonstrator; returns the simulator and the actions taken.
fn demonstrate(task: Task, spec: &ClothSpec) -> (Sim, Vec<PickPlace>) {
    let mut s = sim(spec);
    let mut expert = Demonstrator::new(task);
    let mut actions = Vec::new();
    for step in 0..task.steps() {
        let action = expert.action(step, &s).expect("an action");
        let report = pick_and_place(&mut s, &action, &PickPlaceConfig::default()).expect("valid action");
        assert!(report.grasped.is_some(), "{task} step {step} grasps the cloth");
        actions.push(action);
    }
    (s, actions)
}

fn ratio(spec: &ClothSpec, s: &Sim) -> f64 {
    area_ratio(flat_area_px(spec), s.cloth())
}

#[test]
fn double_triangle() {
    let spec = Task::DoubleTriangle.demo_cloth();
    let (s, _) = demonstrate(Task::DoubleTriangle, &spec);
    let r = ratio(&spec, &s);
    eprintln!("double triangle: area {r:.3}, height {:.1} mm", max_height_m(s.cloth()) * 1000.0);
    assert!((0.18..0.34).contains(&r), "area ratio {r}");
    assert!(max_height_m(s.cloth()) > TWO_LAYERS_M + 0.008, "folds overlap in more than two layers");
}

#[test]
fn double_straight() {
    let spec = Task::DoubleStraight.demo_cloth();
    let (s, _) = demonstrate(Task::DoubleStraight, &spec);
    let r = ratio(&spec, &s);
    eprintln!("double straight: area {r:.3}, height {:.1} mm", max_height_m(s.cloth()) * 1000.0);
    assert!((0.18..0.36).contains(&r), "area ratio {r}");
    assert!(max_height_m(s.cloth()) > TWO_LAYERS_M + 0.008);
}

#[test]
fn all_corners_inward() {
    let spec = Task::AllCornersInward.demo_cloth();
    let centre = keypoint(&sim(&spec), 8).xy();
    let (s, _) = demonstrate(Task::AllCornersInward, &spec);
    let r = ratio(&spec, &s);
    let dists: Vec<f32> = (0..4).map(|k| (keypoint(&s, k).xy() - centre).norm()).collect();
    eprintln!("all corners inward: area {r:.3}, corners {dists:?} m from the centre");
    // 90 % of the way leaves each corner 24 mm from the centre as measured
    // flat; after folding each lies 7 to 9 mm from it.
    assert!(dists.iter().all(|&d| d < 0.03), "corners at {dists:?} m from the centre");
    assert!((0.35..0.7).contains(&r), "area ratio {r}");
}

#[test]
fn corners_edges_inward() {
    let spec = Task::CornersEdgesInward.demo_cloth();
    let (s, actions) = demonstrate(Task::CornersEdgesInward, &spec);
    let r = ratio(&spec, &s);
    let goal = |a: &PickPlace| Vector2::new(a.place_m[0], a.place_m[1]);
    let dists: Vec<f32> =
        [0, 2, 1, 3].iter().zip(&actions).map(|(&k, a)| (keypoint(&s, k).xy() - goal(a)).norm()).collect();
    eprintln!("corners edges inward: area {r:.3}, corners {dists:?} m from their goals");
    // Each later fold drags the earlier corners a little (measured: at most 18 mm).
    assert!(dists.iter().sum::<f32>() / 4.0 < 0.025, "corners at {dists:?} m from their goals");
    assert!(dists.iter().all(|&d| d < 0.03), "corners at {dists:?} m from their goals");
    assert!((0.3..0.75).contains(&r), "area ratio {r}");
}

#[test]
fn garments_fold_to_about_half() {
    for (task, range) in [(Task::TshirtFold, 0.3..0.65), (Task::ShortsFold, 0.15..0.6)] {
        let spec = task.demo_cloth();
        let (s, _) = demonstrate(task, &spec);
        let r = ratio(&spec, &s);
        eprintln!("{task}: area {r:.3}, height {:.1} mm", max_height_m(s.cloth()) * 1000.0);
        assert!(range.contains(&r), "{task}: area ratio {r}");
        assert!(max_height_m(s.cloth()) > TWO_LAYERS_M - 0.002, "{task} lies in layers");
    }
}
