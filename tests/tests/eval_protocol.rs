//! The evaluation protocol: the oracle scores 0 mm everywhere, the
//! symmetric variant is never above the plain distance, replay folds its
//! own demonstration cloth and fails on rotated ones, and results do not
//! depend on the thread count.

use foldsformer_lab::policies::{Oracle, RandomCorner, Replay};
use foldsformer_lab::reading::{PAPER_ROTATIONS_DEG, PAPER_SIDES, canonical_motion, measured_side, quarter_turn};
use foldsformer_lab::{
    Demonstration, EvalCase, Policy, Scene, Setup, evaluate, paper_cases, pose_cases, pose_validation_cases,
    validation_cases,
};
use foldsformer_sim::pose::CanonicalPose;
use foldsformer_sim::{ClothShape, Task};

fn demo(task: Task, setup: &Setup) -> Demonstration {
    Demonstration::record(task, &task.demo_cloth(), &setup.sim, &setup.pick, setup.camera).expect("demonstration")
}

/// The held-out configurations are the paper's cloths at other poses:
/// 40 a task, none of them one of the paper's, every seed its own.
#[test]
fn validation_configurations_are_held_out_from_the_papers() {
    for task in [Task::DoubleTriangle, Task::DoubleStraight, Task::AllCornersInward, Task::TshirtFold] {
        let (paper, held) = (paper_cases(task), validation_cases(task));
        assert_eq!(held.len(), 40, "{task}");
        for v in &held {
            assert!(paper.iter().any(|p| p.cloth == v.cloth), "{task}: {} is not a cloth of the paper's", v.cloth);
            assert!(!paper.iter().any(|p| p.cloth == v.cloth && p.rotate_deg == v.rotate_deg), "{task}: {v:?}");
            assert!(!paper.iter().any(|p| p.seed == v.seed), "{task}: seed {}", v.seed);
        }
        let seeds: std::collections::HashSet<u64> = held.iter().map(|c| c.seed).collect();
        assert_eq!(seeds.len(), 40, "{task}: one seed a configuration");
    }
}

#[test]
fn oracle_scores_zero_on_every_paper_configuration_of_every_task() {
    let setup = Setup::default();
    for task in [Task::DoubleTriangle, Task::DoubleStraight, Task::AllCornersInward, Task::CornersEdgesInward] {
        let cases = paper_cases(task);
        assert_eq!(cases.len(), 40);
        let report =
            evaluate(task, &|| Box::new(Oracle::default()), &demo(task, &setup), &cases, &setup, 2, &|_| {}).unwrap();
        for c in &report.configs {
            assert_eq!(c.mean_mm, 0.0, "{task} {:?}", c.case);
            assert!(c.symmetric_mm <= c.mean_mm);
            assert_eq!(c.iou, 1.0);
        }
    }
}

/// On `pose` the reference is the pose-canonical demonstrator, which the
/// oracle is: 0 mm by construction at every rotation and size, a quarter
/// of the set a task (every sixth configuration) to keep the suite short.
#[test]
fn oracle_scores_zero_on_the_pose_set() {
    let setup = Setup::default();
    for task in Task::ALL {
        let cases: Vec<EvalCase> = pose_cases(task).into_iter().step_by(6).collect();
        assert!(cases.iter().any(|c| c.rotate_deg > 180.0), "{task}: the subset turns past 180 deg");
        let report =
            evaluate(task, &|| Box::new(Oracle::default()), &demo(task, &setup), &cases, &setup, 2, &|_| {}).unwrap();
        for c in &report.configs {
            assert_eq!(c.mean_mm, 0.0, "{task} {:?}", c.case);
            assert_eq!(c.iou, 1.0, "{task} {:?}", c.case);
        }
    }
}

/// `--views quarter` on the first observation of every configuration of
/// the four folding tasks (paper, pose, pose-validation): squares are never
/// turned; a rectangle is turned exactly where its rotation, in the
/// pose-canonical demonstrator's window [-67.5, 112.5), lies outside the
/// network's [-22.5, 67.5): back a quarter above it, on a quarter below.
#[test]
fn quarter_turns_only_rectangles_outside_the_window() {
    let setup = Setup::default();
    let mut turned = 0;
    for task in [Task::DoubleTriangle, Task::DoubleStraight, Task::AllCornersInward, Task::CornersEdgesInward] {
        for case in [paper_cases(task), pose_cases(task), pose_validation_cases(task)].concat() {
            let scene = Scene::new(&setup.sim, &case.spec(), setup.camera).unwrap();
            let frame = scene.frame();
            let deg = quarter_turn(&frame.mask, frame.width_px as usize).deg;
            let canonical = (case.rotate_deg as f64 + 67.5).rem_euclid(180.0) - 67.5;
            let expected = match case.cloth {
                ClothShape::Rect { .. } if canonical >= 67.5 => -90.0,
                ClothShape::Rect { .. } if canonical < -22.5 => 90.0,
                _ => 0.0,
            };
            assert_eq!(deg, expected, "{task} {case:?}");
            turned += usize::from(deg != 0.0);
        }
    }
    assert!(turned > 100, "{turned} rectangles turned");
}

/// `--views canonical` on the first view of every configuration of the
/// four folding tasks (paper, pose, pose-validation): the mask measures the
/// cloth's side to within half a particle; the paper's configurations are
/// not moved; elsewhere the turn and zoom are those that the cloth's true
/// rotation and size call for (its angle in the pose-canonical window,
/// taken to the nearer end of the paper's 0 to 60 deg; a side outside 50 to
/// 59 particles to their middle, 54.5), and the moved mask measures inside.
#[test]
fn canonical_views_bring_every_cloth_into_the_papers_poses() {
    let setup = Setup::default();
    let (mut turned, mut zoomed) = (0, 0);
    for task in [Task::DoubleTriangle, Task::DoubleStraight, Task::AllCornersInward, Task::CornersEdgesInward] {
        let paper = paper_cases(task);
        for case in [paper.clone(), pose_cases(task), pose_validation_cases(task)].concat() {
            let scene = Scene::new(&setup.sim, &case.spec(), setup.camera).unwrap();
            let frame = scene.frame();
            let w = frame.width_px as usize;
            let (side, square) = match case.cloth {
                ClothShape::Square { n } => (n, true),
                ClothShape::Rect { nx, .. } => (nx, false),
                ClothShape::Garment { .. } => unreachable!("folding tasks fold grids"),
            };
            let measured = measured_side(&frame.mask, w).unwrap();
            assert!((measured - side as f64).abs() < 0.5, "{task} {case:?}: measured {measured:.2} particles");
            let motion = canonical_motion(&frame.mask, w);
            if paper.contains(&case) {
                assert_eq!(motion, foldsformer_policy::Motion::IDENTITY, "{task} {case:?}");
            }
            // What the true pose calls for.
            let angle = if square {
                CanonicalPose::of(&case.cloth, case.rotate_deg).canonical_deg
            } else {
                let c = CanonicalPose::of(&case.cloth, case.rotate_deg).canonical_deg;
                c + quarter_turn(&frame.mask, w).deg
            };
            let [lo, hi] = PAPER_ROTATIONS_DEG;
            let turn = angle.clamp(lo, hi) - angle + quarter_turn(&frame.mask, w).deg;
            assert!(
                (motion.deg - turn).abs() < 1.5,
                "{task} {case:?}: turned {} deg, its pose calls for {turn}",
                motion.deg
            );
            let zoom = if (50..=59).contains(&side) { side as f64 } else { 54.5 };
            let zoom = ((zoom - 1.0) / (side as f64 - 1.0)) as f32;
            assert!(
                (motion.scale - zoom).abs() < 0.01,
                "{task} {case:?}: zoomed {}, its size calls for {zoom}",
                motion.scale
            );
            // Moved, the cloth measures inside the paper's sizes.
            let moved: Vec<bool> = motion
                .warp(&frame.mask.iter().map(|m| f32::from(u8::from(*m))).collect::<Vec<_>>(), w)
                .iter()
                .map(|v| *v > 0.5)
                .collect();
            let after = measured_side(&moved, w).unwrap();
            assert!((PAPER_SIDES[0] - 0.5..PAPER_SIDES[1] + 0.5).contains(&after), "{task} {case:?}: {after:.2} moved");
            turned += usize::from(motion.deg != 0.0);
            zoomed += usize::from(motion.scale != 1.0);
        }
    }
    eprintln!("{turned} turned, {zoomed} zoomed");
    assert!(turned > 200 && zoomed > 200, "{turned} turned, {zoomed} zoomed");
}

#[test]
fn replay_folds_its_own_cloth_and_fails_on_rotated_ones() {
    let setup = Setup::default();
    let task = Task::DoubleTriangle;
    let d = demo(task, &setup);
    let own = [EvalCase { cloth: ClothShape::Square { n: 55 }, rotate_deg: 0.0, seed: 0 }];
    let turned = [
        EvalCase { cloth: ClothShape::Square { n: 55 }, rotate_deg: 30.0, seed: 0 },
        EvalCase { cloth: ClothShape::Square { n: 55 }, rotate_deg: 45.0, seed: 0 },
    ];
    let on_own = evaluate(task, &|| Box::new(Replay), &d, &own, &setup, 1, &|_| {}).unwrap();
    let on_turned = evaluate(task, &|| Box::new(Replay), &d, &turned, &setup, 1, &|_| {}).unwrap();
    eprintln!("replay: {:.2} mm on its own cloth, {:.2} mm rotated", on_own.mean_mm, on_turned.mean_mm);
    // Pixel picks and places land within a pixel (2.4 mm) of the expert's.
    assert!(on_own.mean_mm < 5.0, "own cloth: {} mm", on_own.mean_mm);
    assert!(on_turned.mean_mm > 30.0, "rotated: {} mm", on_turned.mean_mm);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let setup = Setup::default();
    let task = Task::AllCornersInward;
    let d = demo(task, &setup);
    let cases: Vec<EvalCase> = paper_cases(task).into_iter().step_by(7).collect();
    let make: &(dyn Fn() -> Box<dyn Policy> + Sync) = &|| Box::new(RandomCorner::default());
    let one = evaluate(task, make, &d, &cases, &setup, 1, &|_| {}).unwrap();
    let three = evaluate(task, make, &d, &cases, &setup, 3, &|_| {}).unwrap();
    let strip = |r: &foldsformer_lab::Report| {
        r.configs.iter().map(|c| (c.mean_mm.to_bits(), c.symmetric_mm.to_bits(), c.iou.to_bits())).collect::<Vec<_>>()
    };
    assert_eq!(strip(&one), strip(&three));
    assert!(one.mean_mm > 20.0, "random corners fold badly: {} mm", one.mean_mm);
}
