//! 1,000 seeded random pick-and-places on small and paper-size cloths,
//! including picks off the cloth, places outside the view, very short and
//! very long moves: no NaN, no particle below the table, none flung more
//! than 1 m, and picks off the cloth reported as misses that move nothing.

use foldsformer_sim::{ClothSpec, PickPlace, PickPlaceConfig, pick_and_place};
mod common;
use common::sim;
use nalgebra::Vector2;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

#[test]
fn a_thousand_random_pick_and_places_keep_the_cloth_sane() {
    let mut rng = StdRng::seed_from_u64(20221212);
    let cfg = PickPlaceConfig { max_settle_frames: 60, ..PickPlaceConfig::default() };
    let mut done = 0;
    let mut misses = 0;
    while done < 1000 {
        // Mostly small cloths; every 25th episode a paper-size one.
        let paper = done % 25 == 0;
        let (nx, ny) = if paper {
            (rng.random_range(50..60), rng.random_range(40..60))
        } else {
            (rng.random_range(2..16), rng.random_range(2..16))
        };
        let spec = ClothSpec::rect(nx, ny).rotated(rng.random_range(-180.0..180.0));
        let mut s = sim(&spec);
        for _ in 0..if paper { 2 } else { 5 } {
            let before = s.cloth().positions.clone();
            let anchor = before[rng.random_range(0..before.len())].xy();
            let pick = match rng.random_range(0..4) {
                0 => Vector2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)), // anywhere, often off the cloth
                _ => anchor + Vector2::new(rng.random_range(-0.01..0.01), rng.random_range(-0.01..0.01)),
            };
            let place = match rng.random_range(0..4) {
                0 => pick + Vector2::new(rng.random_range(-0.002..0.002), rng.random_range(-0.002..0.002)), // very short
                1 => Vector2::new(rng.random_range(-0.9..0.9), rng.random_range(-0.9..0.9)), // often outside the view
                _ => Vector2::new(rng.random_range(-0.25..0.25), rng.random_range(-0.25..0.25)),
            };
            let report = pick_and_place(&mut s, &PickPlace::new(pick, place), &cfg).expect("finite action");
            let pos = &s.cloth().positions;
            match report.grasped {
                None => {
                    misses += 1;
                    let nearest = before.iter().map(|p| (p.xy() - pick).norm()).fold(f32::INFINITY, f32::min);
                    assert!(nearest > 0.03, "a miss with a particle {nearest} m from the pick");
                    assert_eq!(pos, &before, "a miss moved the cloth");
                    assert_eq!(report.frames, 0);
                }
                Some(g) => assert!((before[g].xy() - pick).norm() < cfg.grasp_reach_m),
            }
            for (p, q) in pos.iter().zip(&before) {
                assert!(p.iter().all(|c| c.is_finite()), "NaN after episode {done}");
                assert!(p.z > 0.0, "a particle went below the table: {p:?}");
                // Beyond what the picker itself travelled this action.
                let flung = (p - q).norm() - (place - pick).norm();
                assert!(flung < 1.0, "a particle was flung {flung} m");
            }
            done += 1;
        }
    }
    assert!(misses > 50, "the run included misses ({misses})");
}
