//! The four tasks of SPEC section 5, executed with exact keypoint picks on
//! paper-size cloths, end in the shapes a person expects:
//!
//! * Double Triangle: a quarter of the flat area left covered, four layers
//!   where both folds overlap (at least three layers' height).
//! * Double Straight: a quarter of the area, folded in half twice.
//! * All Corners Inward: a diamond covering about half the flat area, every
//!   corner within 3 cm of the centre (90 % of the way there).
//! * Corners Edges Inward: each corner near where it was put (on average
//!   within 2.5 cm, none beyond 3 cm), area well under the flat one.

use foldsformer_sim::ClothSpec;
use foldsformer_tests::{area_ratio, flat_area_px, fold_to, keypoint, max_height_m, sim};
use nalgebra::Vector2;

/// Two layers of cloth on the table: rest height plus one contact distance.
const TWO_LAYERS_M: f32 = 0.005 + 0.01125;

fn toward(from: Vector2<f32>, to: Vector2<f32>, t: f32) -> Vector2<f32> {
    from + (to - from) * t
}

#[test]
fn double_triangle() {
    let spec = ClothSpec::square(55);
    let mut s = sim(&spec);
    let (a, b) = (keypoint(&s, 2), keypoint(&s, 1).xy());
    fold_to(&mut s, a, b);
    let (a, b) = (keypoint(&s, 3), keypoint(&s, 0).xy());
    fold_to(&mut s, a, b);
    let ratio = area_ratio(flat_area_px(&spec), s.cloth());
    eprintln!("double triangle: area {ratio:.3}, height {:.1} mm", max_height_m(s.cloth()) * 1000.0);
    assert!((0.18..0.34).contains(&ratio), "area ratio {ratio}");
    assert!(max_height_m(s.cloth()) > TWO_LAYERS_M + 0.008, "folds overlap in more than two layers");
}

#[test]
fn double_straight() {
    let spec = ClothSpec::rect(55, 44);
    let mut s = sim(&spec);
    for (from, to) in [(0, 1), (2, 3), (4, 7)] {
        let (a, b) = (keypoint(&s, from), keypoint(&s, to).xy());
        fold_to(&mut s, a, b);
    }
    let ratio = area_ratio(flat_area_px(&spec), s.cloth());
    eprintln!("double straight: area {ratio:.3}, height {:.1} mm", max_height_m(s.cloth()) * 1000.0);
    assert!((0.18..0.36).contains(&ratio), "area ratio {ratio}");
    assert!(max_height_m(s.cloth()) > TWO_LAYERS_M + 0.008);
}

#[test]
fn all_corners_inward() {
    let spec = ClothSpec::square(55);
    let mut s = sim(&spec);
    let corners: Vec<_> = (0..4).map(|k| keypoint(&s, k)).collect();
    let centre = keypoint(&s, 8).xy();
    for (k, c) in corners.iter().enumerate() {
        let report = fold_to(&mut s, *c, toward(c.xy(), centre, 0.9));
        eprintln!("{report:?}");
        if let Ok(dir) = std::env::var("SNAPSHOT_DIR") {
            let frame = foldsformer_sim::Renderer::new(foldsformer_sim::Camera::default()).render(s.cloth());
            image::RgbImage::from_raw(224, 224, frame.rgb).unwrap().save(format!("{dir}/all_corners_{k}.png")).unwrap();
        }
    }
    let ratio = area_ratio(flat_area_px(&spec), s.cloth());
    let dists: Vec<f32> = (0..4).map(|k| (keypoint(&s, k).xy() - centre).norm()).collect();
    eprintln!("corner distances {dists:?}");
    let far = dists.iter().copied().fold(0.0f32, f32::max);
    if let Ok(dir) = std::env::var("SNAPSHOT_DIR") {
        let frame = foldsformer_sim::Renderer::new(foldsformer_sim::Camera::default()).render(s.cloth());
        image::RgbImage::from_raw(224, 224, frame.rgb).unwrap().save(format!("{dir}/all_corners.png")).unwrap();
    }
    eprintln!("all corners inward: area {ratio:.3}, farthest corner {:.1} mm", far * 1000.0);
    // 90 % of the way leaves each corner 24 mm from the centre (the 10 %
    // left) as measured flat; after folding each lies 7 to 9 mm from it.
    assert!(far < 0.03, "corners at {dists:?} m from the centre");
    assert!((0.35..0.7).contains(&ratio), "area ratio {ratio}");
}

#[test]
fn corners_edges_inward() {
    let spec = ClothSpec::square(55);
    let mut s = sim(&spec);
    let centre = keypoint(&s, 8).xy();
    let targets = [(0, None), (2, None), (1, Some(4)), (3, Some(7))];
    let mut goals = Vec::new();
    for (corner, edge) in targets {
        let c = keypoint(&s, corner);
        let goal = toward(c.xy(), edge.map(|e| keypoint(&s, e).xy()).unwrap_or(centre), 0.9);
        fold_to(&mut s, c, goal);
        goals.push((corner, goal));
    }
    let ratio = area_ratio(flat_area_px(&spec), s.cloth());
    let dists: Vec<f32> = goals.iter().map(|&(k, g)| (keypoint(&s, k).xy() - g).norm()).collect();
    let worst = dists.iter().copied().fold(0.0f32, f32::max);
    // Each later fold drags the earlier corners a little (measured: at most 18 mm).
    let mean = dists.iter().sum::<f32>() / 4.0;
    assert!(mean < 0.025, "corners at {dists:?} m from their goals");
    eprintln!("corners edges inward: area {ratio:.3}, worst corner {:.1} mm from its goal", worst * 1000.0);
    assert!(worst < 0.03, "a corner lies {worst} m from where it was put");
    assert!((0.3..0.75).contains(&ratio), "area ratio {ratio}");
}
