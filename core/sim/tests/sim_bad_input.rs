//! Bad input gives a typed error with a clear message; nothing panics.

use foldsformer_sim::{
    Camera, ClothShape, ClothSpec, Outline, PickPlace, PickPlaceConfig, PixelAction, Sim, SimConfig, SimError,
    pick_and_place,
};
use nalgebra::Vector2;

#[test]
fn bad_cloths_are_refused_with_a_clear_message() {
    let cases: Vec<(ClothSpec, &str)> = vec![
        (ClothSpec::square(0), "at least 2 x 2"),
        (ClothSpec::rect(1, 10), "at least 2 x 2"),
        (ClothSpec::square(10_000), "too large"),
        (ClothSpec { spacing_m: 0.0, ..ClothSpec::square(10) }, "spacing"),
        (ClothSpec { spacing_m: -0.01, ..ClothSpec::square(10) }, "spacing"),
        (ClothSpec { spacing_m: f32::NAN, ..ClothSpec::square(10) }, "spacing"),
        (ClothSpec::square(10).rotated(f32::NAN), "rotation"),
        (ClothSpec::square(10).rotated(f32::INFINITY), "rotation"),
        (ClothSpec { center_xy_m: [f32::NAN, 0.0], ..ClothSpec::square(10) }, "centre"),
    ];
    for (spec, needle) in cases {
        let err = Sim::new(SimConfig::default(), &spec).expect_err("refused");
        assert!(err.to_string().contains(needle), "{spec:?}: {err}");
    }
}

#[test]
fn bad_text_is_refused() {
    for bad in ["", "square", "square:", "square:-3", "square:abc", "rect:55", "rect:55x", "circle:4", "square:1"] {
        let err = bad.parse::<ClothShape>().expect_err(bad);
        assert!(matches!(err, SimError::Parse { .. } | SimError::GridTooSmall { .. }), "{bad}: {err}");
    }
    for bad in ["", "1,2", "1,2:3", "a,b:c,d", "1,2:3,4:5", "nan,1:2,3", "inf,1:2,3", "1;2:3;4"] {
        let err = bad.parse::<PixelAction>().expect_err(bad);
        assert!(err.to_string().contains("PICK_U,PICK_V:PLACE_U,PLACE_V"), "{bad}: {err}");
    }
    assert!("12.5,30:100,200.25".parse::<PixelAction>().is_ok());
}

#[test]
fn bad_actions_and_configs_are_refused() {
    let mut sim = Sim::new(SimConfig::default(), &ClothSpec::square(10)).unwrap();
    for (pick, place) in [
        (Vector2::new(f32::NAN, 0.0), Vector2::new(0.0, 0.0)),
        (Vector2::new(0.0, 0.0), Vector2::new(0.0, f32::INFINITY)),
        (Vector2::new(0.0, 0.0), Vector2::new(1e9, 0.0)),
    ] {
        assert!(pick_and_place(&mut sim, &PickPlace::new(pick, place), &PickPlaceConfig::default()).is_err());
    }
    let bad = PickPlaceConfig { speed_mps: 0.0, ..PickPlaceConfig::default() };
    let ok = PickPlace::new(Vector2::zeros(), Vector2::zeros());
    assert!(pick_and_place(&mut sim, &ok, &bad).unwrap_err().to_string().contains("speed_mps"));
    let bad = SimConfig { substeps: 0, ..SimConfig::default() };
    assert!(Sim::new(bad, &ClothSpec::square(10)).unwrap_err().to_string().contains("substeps"));
    let bad = SimConfig { contact_distance_m: f32::NAN, ..SimConfig::default() };
    assert!(Sim::new(bad, &ClothSpec::square(10)).is_err());
    let cam = Camera::default();
    let depth = vec![0.65; cam.pixels()];
    let err = PickPlace::from_pixels(&cam, &depth, Vector2::new(300.0, 10.0), Vector2::new(5.0, 5.0)).unwrap_err();
    assert!(err.to_string().contains("outside"), "{err}");
    assert!(PickPlace::from_pixels(&cam, &depth[..10], Vector2::new(3.0, 1.0), Vector2::new(5.0, 5.0)).is_err());
    assert!(Camera::new(0).is_err());
}

#[test]
fn bad_outlines_are_refused() {
    let p = Vector2::new;
    let err = Outline::new(vec![p(0.0, 0.0), p(0.1, 0.1), p(0.1, 0.0), p(0.0, 0.1)]).unwrap_err();
    assert!(err.to_string().contains("cross"), "{err}");
    assert!(Outline::new(vec![]).unwrap_err().to_string().contains("at least 3"));
}
