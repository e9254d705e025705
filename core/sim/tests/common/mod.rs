//! Helpers shared by the simulator's tests (`core/sim/tests/`): building a
//! simulator, running keypoint folds, and the checks a person would make by
//! eye (where the fold is, whether layers pass through each other).

// Each test file uses some of the helpers.
#![allow(dead_code)]

use foldsformer_sim::{
    Camera, Cloth, ClothSpec, PickPlace, PickPlaceConfig, PickPlaceReport, Renderer, Sim, SimConfig, keypoints,
    pick_and_place,
};
use nalgebra::{Vector2, Vector3};

/// A simulator with the default configuration and the given cloth.
pub fn sim(spec: &ClothSpec) -> Sim {
    Sim::new(SimConfig::default(), spec).expect("valid cloth")
}

/// The current position of grid keypoint `k` (0..=8).
pub fn keypoint(sim: &Sim, k: usize) -> Vector3<f32> {
    keypoints::grid_keypoints(sim.cloth()).expect("a grid cloth")[k]
}

/// Moves the particle at keypoint `from` onto the point `to` with the default picker.
pub fn fold_to(sim: &mut Sim, from: Vector3<f32>, to: Vector2<f32>) -> PickPlaceReport {
    let action = PickPlace::new(from.xy(), to);
    pick_and_place(sim, &action, &PickPlaceConfig::default()).expect("valid action")
}

/// Largest stretch of any stretch constraint relative to its rest length (1.0 = rest).
pub fn max_stretch_ratio(cloth: &Cloth) -> f32 {
    cloth
        .constraints()
        .iter()
        .filter(|c| c.kind == foldsformer_sim::topology::ConstraintKind::Stretch)
        .map(|c| (cloth.positions[c.i as usize] - cloth.positions[c.j as usize]).norm() / c.rest_m)
        .fold(0.0, f32::max)
}

/// Checks that every particle of `upper` lies above every particle of
/// `lower` that it overlaps (horizontal distance under half a spacing).
/// Returns the number of overlapping pairs and the violations, each as
/// (upper, lower, upper z - lower z).
pub fn layer_violations(cloth: &Cloth, upper: &[usize], lower: &[usize]) -> (usize, Vec<(usize, usize, f32)>) {
    let reach = cloth.spec().spacing_m / 2.0;
    let mut overlapping = 0;
    let mut bad = Vec::new();
    for &a in upper {
        let pa = cloth.positions[a];
        for &b in lower {
            let pb = cloth.positions[b];
            if (pa.xy() - pb.xy()).norm() < reach {
                overlapping += 1;
                if pa.z <= pb.z {
                    bad.push((a, b, pa.z - pb.z));
                }
            }
        }
    }
    (overlapping, bad)
}

/// Cloth area seen by the default camera, as a fraction of the flat cloth's.
pub fn area_ratio(flat_px: usize, cloth: &Cloth) -> f64 {
    let frame = Renderer::new(Camera::default()).render(cloth);
    frame.mask_area_px() as f64 / flat_px as f64
}

/// Mask area of the cloth in its initial flat pose (px).
pub fn flat_area_px(spec: &ClothSpec) -> usize {
    let s = sim(spec);
    Renderer::new(Camera::default()).render(s.cloth()).mask_area_px()
}

/// Height of the highest particle above the table (m).
pub fn max_height_m(cloth: &Cloth) -> f32 {
    cloth.positions.iter().map(|p| p.z).fold(0.0, f32::max)
}
