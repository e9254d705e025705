//! Real folds of a paper-size (55 x 55) square: the corner lands where it
//! was placed, the folded layer stays on top of the layer it covers, and no
//! stretch edge is left more than 10 % longer than at rest.

use foldsformer_sim::ClothSpec;
mod common;
use common::{fold_to, keypoint, layer_violations, max_stretch_ratio, sim};

const N: usize = 55;

fn check_fold(from: usize, to: usize, upper_side: impl Fn(usize, usize) -> Option<bool>) {
    let mut s = sim(&ClothSpec::square(N));
    let place = keypoint(&s, to).xy();
    let pick = keypoint(&s, from);
    let report = fold_to(&mut s, pick, place);
    let grasped = report.grasped.expect("the corner is grasped");
    eprintln!("{report:?}");
    assert!(report.settled, "the cloth settles: {report:?}");
    let cloth = s.cloth();
    let dist = (cloth.positions[grasped].xy() - place).norm();
    // Measured: 3.7 mm (adjacent corner) and 4.8 mm (opposite corner).
    eprintln!("corner {from} lies {:.1} mm from the place point", dist * 1000.0);
    assert!(dist < 0.010, "corner {from} lies {:.1} mm from the place point", dist * 1000.0);
    let (mut upper, mut lower) = (Vec::new(), Vec::new());
    for y in 0..N {
        for x in 0..N {
            match upper_side(x, y) {
                Some(true) => upper.push(y * N + x),
                Some(false) => lower.push(y * N + x),
                None => {}
            }
        }
    }
    let (pairs, bad) = layer_violations(cloth, &upper, &lower);
    assert!(pairs > 500, "the folded layer covers the other: {pairs} overlapping pairs");
    assert!(
        bad.is_empty(),
        "{} of {pairs} overlapping pairs inverted, first {:?}",
        bad.len(),
        &bad[..bad.len().min(5)]
    );
    // Measured: 9.4 % (adjacent corner) and 5.3 % (opposite corner).
    let stretch = max_stretch_ratio(cloth);
    eprintln!("max stretch {:.1} %", (stretch - 1.0) * 100.0);
    assert!(stretch < 1.10, "a stretch edge is {:.1} % over its rest length", (stretch - 1.0) * 100.0);
}

#[test]
fn corner_onto_adjacent_corner() {
    // Corner 0 (0, 0) onto corner 1 (0, N-1): the half y < N/2 folds over y > N/2.
    // Rows next to the fold line bend round it and are left out.
    let mid = (N - 1) as f32 / 2.0;
    check_fold(0, 1, |_, y| {
        let d = y as f32 - mid;
        if d.abs() < 3.0 { None } else { Some(d < 0.0) }
    });
}

#[test]
fn corner_onto_opposite_corner() {
    // Corner 0 onto corner 3: the triangle x + y < N-1 folds over the other.
    let diag = (N - 1) as f32;
    check_fold(0, 3, |x, y| {
        let d = (x + y) as f32 - diag;
        if d.abs() < 4.0 { None } else { Some(d < 0.0) }
    });
}
