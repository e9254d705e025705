//! A flat cloth left alone stays put, and the same run twice is bit-identical.

use foldsformer_sim::{ClothSpec, Grasp, PickPlace, PickPlaceConfig, pick_and_place};
mod common;
use common::{fold_to, keypoint, sim};

#[test]
fn flat_cloth_left_alone_for_ten_seconds_moves_less_than_half_a_millimetre() {
    for spec in
        [ClothSpec::square(55), ClothSpec::rect(50, 40).rotated(30.0), ClothSpec::new("tshirt".parse().unwrap())]
    {
        let mut s = sim(&spec);
        let start = s.cloth().positions.clone();
        let frames = (10.0 / s.config().frame_dt_s).round() as usize;
        for _ in 0..frames {
            s.step_frame(None::<Grasp>);
        }
        let worst = s.cloth().positions.iter().zip(&start).map(|(a, b)| (a - b).norm()).fold(0.0f32, f32::max);
        assert!(worst < 0.0005, "{:?}: a particle moved {:.3} mm", spec.shape, worst * 1000.0);
    }
}

#[test]
fn same_configuration_gives_bit_identical_positions() {
    let run = || {
        let mut s = sim(&ClothSpec::rect(40, 32).rotated(17.0));
        let (a, b) = (keypoint(&s, 0), keypoint(&s, 3).xy());
        fold_to(&mut s, a, b);
        let action = PickPlace::new(keypoint(&s, 2).xy(), keypoint(&s, 8).xy());
        pick_and_place(&mut s, &action, &PickPlaceConfig::default()).unwrap();
        s.cloth().positions.iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect::<Vec<u32>>()
    };
    assert_eq!(run(), run());
}
