//! A run continued from a step's saved state (the positions and
//! `Sim::solver_state` in its byte form, as an archive keeps them) goes on
//! exactly as the original did. With the positions alone (the cloth at
//! rest, all awake, a new pair list) it drifts by millimetres.

use foldsformer_sim::{ClothSpec, Sim, SimConfig, SolverState};
use nalgebra::Vector3;
mod common;
use common::{fold_to, keypoint, sim};

fn mean_mm(a: &[Vector3<f32>], b: &[Vector3<f32>]) -> f32 {
    a.iter().zip(b).map(|(p, q)| (p - q).norm()).sum::<f32>() / a.len() as f32 * 1000.0
}

#[test]
fn a_run_continued_from_a_saved_state_goes_on_exactly_as_the_original() {
    let spec = ClothSpec { rotate_deg: 30.0, ..ClothSpec::square(50) };
    let mut original = sim(&spec);
    // The first fold: a corner onto the opposite one.
    let (from, to) = (keypoint(&original, 0), keypoint(&original, 3).xy());
    fold_to(&mut original, from, to);
    let positions = original.cloth().positions.clone();
    let bytes = original.solver_state().to_bytes();
    let state = SolverState::from_bytes(&bytes).unwrap();
    assert!(state.sleeping() > 0, "some particles sleep after the fold");

    let mut resumed = Sim::new(SimConfig::default(), &spec).unwrap();
    resumed.set_state(&positions, &state).unwrap();
    let mut rested = Sim::new(SimConfig::default(), &spec).unwrap();
    rested.set_positions(&positions).unwrap();
    // The second fold, in all three.
    let (from, to) = (keypoint(&original, 1), keypoint(&original, 2).xy());
    for s in [&mut original, &mut resumed, &mut rested] {
        fold_to(s, from, to);
    }
    let at_rest = mean_mm(&original.cloth().positions, &rested.cloth().positions);
    eprintln!("{} bytes of solver state; from the positions alone the next fold ends {at_rest:.2} mm off", bytes.len());
    assert_eq!(resumed.cloth().positions, original.cloth().positions, "the same cloth, bit for bit");

    // Damaged or foreign states are refused, never a panic.
    for cut in [0, 1, bytes.len() / 2, bytes.len() - 1] {
        assert!(SolverState::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
    }
    let mut other_version = bytes.clone();
    other_version[0] = 99;
    let e = SolverState::from_bytes(&other_version).unwrap_err().to_string();
    assert!(e.contains("version 99"), "{e}");
    let mut other = sim(&ClothSpec::square(40));
    assert!(other.set_state(&other.cloth().positions.clone(), &state).is_err());
}
