//! The evaluation protocol of SPEC section 10: fold each configuration with
//! the policy, compare the final cloth with the demonstrator's on the same
//! configuration. Parallel over configurations; the result does not depend
//! on the thread count (each configuration is simulated on its own, in
//! order, and results are gathered by index).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use foldsformer_sim::metrics::{WrinkleConfig, iou, mean_particle_distance_mm, wrinkle_ratio};
use foldsformer_sim::{ClothKind, ClothShape, ClothSpec, Task};
use serde::{Deserialize, Serialize};

use crate::demonstration::Demonstration;
use crate::episode::{EpisodeConfig, EpisodeObserver, NoObserver, Setup, expert_states, run_episode_observed};
use crate::error::LabError;
use crate::policy::Policy;
use crate::reading::Reading;
use crate::symmetry::{cloth_symmetries, mapped_state};

/// One test configuration, as a configs file lists it:
/// `{"cloth": {"kind": "square", "n": 52}, "rotate_deg": 30, "seed": 7}`
/// (`cloth` also takes `{"kind": "rect", "nx": 55, "ny": 44}` and
/// `{"kind": "garment", "garment": "tshirt"}`; `seed` defaults to 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalCase {
    /// The cloth's shape (particles per side for grids).
    pub cloth: ClothShape,
    /// Rotation about the vertical (deg).
    pub rotate_deg: f32,
    /// Seed for the policy's random draws.
    #[serde(default)]
    pub seed: u64,
}

impl EvalCase {
    /// The cloth laid out for this case.
    pub fn spec(&self) -> ClothSpec {
        ClothSpec::new(self.cloth).rotated(self.rotate_deg)
    }
}

/// The paper's 40 configurations for a task (SPEC section 10): 10 sizes x
/// rotations 0, 30, 45, 60 deg. Squares: 31.25 .. 36.875 cm in 0.625 cm
/// steps, i.e. 50 .. 59 particles a side. Rectangles: 31.25 x 27.5 ..
/// 36.875 x 32.5 cm in 0.625 x 0.5 cm steps, the short side rounded to whole
/// particles (44, 45, 46, 46, 47, 48, 49, 50, 50, 51). Garments have one
/// size: 40 rotations, 9 deg apart. Seeds are the case index.
pub fn paper_cases(task: Task) -> Vec<EvalCase> {
    cases_at(task, [0.0, 30.0, 45.0, 60.0], 0.0, 0)
}

/// 40 configurations held out from the paper's, for choosing what the
/// paper leaves open (a decoding, a checkpoint) without looking at the
/// paper's 40: the same 10 sizes at rotations 10, 20, 40 and 50 deg
/// (garments: 4.5 deg past each of the paper's), seeds 40 to 79. Ours.
pub fn validation_cases(task: Task) -> Vec<EvalCase> {
    cases_at(task, [10.0, 20.0, 40.0, 50.0], 4.5, 40)
}

/// Our any-pose set (ours, not the paper's): the full circle every 15 deg
/// (0 to 345), grids of 44 to 64 particles a side every 4 (44, 48, .., 64;
/// a rectangle's short side by the paper's rule, 0.5 cm for each 0.625 cm
/// of the long one: 39 to 55), kept where the flat cloth lies wholly in
/// the camera's view (`Setup::sees_whole`: the largest fit only near 0 deg
/// modulo 90); garments every 15 deg. Seeds count up from 10,000, apart
/// from the paper's (0 to 39) and the validation's (40 to 79).
pub fn pose_cases(task: Task) -> Vec<EvalCase> {
    any_pose_cases(task, 0.0, &[44, 48, 52, 56, 60, 64], 10_000)
}

/// Held out from `pose_cases`, for choosing among any-pose models: the full
/// circle every 15 deg from 5 deg, sizes 46, 50, .., 62; seeds from 20,000.
pub fn pose_validation_cases(task: Task) -> Vec<EvalCase> {
    any_pose_cases(task, 5.0, &[46, 50, 54, 58, 62], 20_000)
}

/// The short side of a rectangle whose long side has `nx` particles, by
/// the paper's rule (SPEC section 10): 27.5 cm at 50 particles (31.25 cm),
/// 0.5 cm more for each particle more, rounded to whole particles.
fn rect_short_side(nx: usize) -> usize {
    ((27.5 + 0.5 * (nx as f32 - 50.0)) / 0.625).round() as usize
}

fn any_pose_cases(task: Task, from_deg: f32, sides: &[usize], first_seed: u64) -> Vec<EvalCase> {
    let setup = crate::Setup::default();
    let shapes: Vec<ClothShape> = match task.cloth_kind() {
        ClothKind::Garment(garment) => vec![ClothShape::Garment { garment }],
        ClothKind::Square => sides.iter().map(|&n| ClothShape::Square { n }).collect(),
        ClothKind::Rect => sides.iter().map(|&nx| ClothShape::Rect { nx, ny: rect_short_side(nx) }).collect(),
    };
    let mut cases = Vec::new();
    for cloth in shapes {
        for k in 0..24 {
            let rotate_deg = from_deg + 15.0 * k as f32;
            let case = EvalCase { cloth, rotate_deg, seed: first_seed + cases.len() as u64 };
            if setup.sees_whole(&case.spec()).unwrap_or(false) {
                cases.push(case);
            }
        }
    }
    cases
}

/// A named configuration set: `paper`, `validation`, `pose` or `pose-validation`.
pub fn named_cases(task: Task, name: &str) -> Option<Vec<EvalCase>> {
    match name {
        "paper" => Some(paper_cases(task)),
        "validation" => Some(validation_cases(task)),
        "pose" => Some(pose_cases(task)),
        "pose-validation" => Some(pose_validation_cases(task)),
        _ => None,
    }
}

/// The names `named_cases` knows.
pub const CASE_SETS: [&str; 4] = ["paper", "validation", "pose", "pose-validation"];

/// 10 sizes x `rotations`, or for garments 40 rotations 9 deg apart from
/// `garment_from_deg`; seeds count up from `first_seed`.
fn cases_at(task: Task, rotations: [f32; 4], garment_from_deg: f32, first_seed: u64) -> Vec<EvalCase> {
    let mut cases = Vec::with_capacity(40);
    match task.cloth_kind() {
        ClothKind::Garment(garment) => {
            for k in 0..40 {
                cases.push(EvalCase {
                    cloth: ClothShape::Garment { garment },
                    rotate_deg: garment_from_deg + 9.0 * k as f32,
                    seed: first_seed + k,
                });
            }
        }
        kind => {
            for size in 0..10usize {
                for &rotate_deg in &rotations {
                    let nx = 50 + size;
                    let cloth = if kind == ClothKind::Square {
                        ClothShape::Square { n: nx }
                    } else {
                        let ny = ((27.5 + 0.5 * size as f32) / 0.625).round() as usize;
                        ClothShape::Rect { nx, ny }
                    };
                    let seed = first_seed + cases.len() as u64;
                    cases.push(EvalCase { cloth, rotate_deg, seed });
                }
            }
        }
    }
    cases
}

/// Checks a list of cases against a task and the setup's camera: each
/// cloth this task folds, at a finite rotation, lying wholly in view.
pub fn check_cases(task: Task, cases: &[EvalCase], setup: &Setup) -> Result<(), LabError> {
    if cases.is_empty() {
        return Err(LabError::Config { index: 0, why: "the list is empty".into() });
    }
    for (index, case) in cases.iter().enumerate() {
        if !task.accepts(&case.cloth) {
            return Err(LabError::Config {
                index,
                why: format!("{task} folds {:?} cloths, not {}", task.cloth_kind(), case.cloth),
            });
        }
        if !case.rotate_deg.is_finite() {
            return Err(LabError::Config {
                index,
                why: format!("rotate_deg {} is not a finite number", case.rotate_deg),
            });
        }
        let whole = setup.sees_whole(&case.spec()).map_err(|e| LabError::Config { index, why: e.to_string() })?;
        if !whole {
            return Err(LabError::Config {
                index,
                why: format!(
                    "{} rotated by {} deg does not lie wholly in the camera's view (every particle {} px inside \
                     the {} px image): give a smaller cloth, or another rotation",
                    case.cloth,
                    case.rotate_deg,
                    crate::episode::VIEW_MARGIN_PX,
                    setup.camera.width_px
                ),
            });
        }
    }
    Ok(())
}

/// The result on one configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The configuration.
    pub case: EvalCase,
    /// Mean particle distance to the demonstrator's final state (mm).
    pub mean_mm: f64,
    /// The smallest such distance over the symmetric variants of the
    /// demonstrator's final state, the plain one included (mm); see `symmetry`.
    pub symmetric_mm: f64,
    /// IoU of the final masks, policy against demonstrator.
    pub iou: f64,
    /// Wrinkle ratio of the policy's final view.
    pub wrinkle_ratio: f64,
    /// Mean time the policy took per step (ms).
    pub policy_ms_per_step: f64,
    /// Steps whose pick found no cloth.
    pub missed_grasps: usize,
}

/// A whole evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The task.
    pub task: Task,
    /// The policy's name.
    pub policy: String,
    /// How a network's heatmaps were read (absent for a policy without
    /// one, and in reports written before the field existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<Reading>,
    /// Mean over configurations of `CaseResult::mean_mm`.
    pub mean_mm: f64,
    /// Its standard deviation (population).
    pub std_mm: f64,
    /// Mean of `CaseResult::symmetric_mm` (the symmetric variant, labelled as such).
    pub symmetric_mean_mm: f64,
    /// Mean IoU of final masks.
    pub miou: f64,
    /// Mean wrinkle ratio.
    pub wrinkle_ratio: f64,
    /// Mean policy time per step (ms).
    pub policy_ms_per_step: f64,
    /// One entry per configuration, in the order given.
    pub configs: Vec<CaseResult>,
}

impl Report {
    /// The header of `table_row`'s Markdown table, with its separator line.
    pub const TABLE_HEADER: &'static str = "| policy | task | mean +- std (mm) | symmetric (mm) | MIoU | wrinkle ratio | time per step |\n|---|---|---|---|---|---|---|";

    /// The paper's Table I cell, mean +- std in mm.
    pub fn table_row(&self) -> String {
        self.table_row_as(&self.policy)
    }

    /// `table_row` with `name` in the policy's column.
    pub fn table_row_as(&self, name: &str) -> String {
        format!(
            "| {} | {} | {:.2} +- {:.2} | {:.2} | {:.3} | {:.3} | {:.1} ms |",
            name,
            self.task,
            self.mean_mm,
            self.std_mm,
            self.symmetric_mean_mm,
            self.miou,
            self.wrinkle_ratio,
            self.policy_ms_per_step
        )
    }
}

/// Evaluates one case.
fn evaluate_case(
    task: Task,
    case: &EvalCase,
    policy: &mut dyn Policy,
    demonstration: &Demonstration,
    setup: &Setup,
    observer: &mut dyn EpisodeObserver,
) -> Result<CaseResult, LabError> {
    let cloth = case.spec();
    let config = EpisodeConfig { cloth: cloth.clone(), seed: case.seed };
    let (mut states, frame) = expert_states(task, &cloth, setup)?;
    observer.expert(&states);
    let episode = run_episode_observed(task, &config, policy, demonstration, setup, observer)?;
    let expert = states.pop().unwrap_or_default();
    let mean_mm = mean_particle_distance_mm(episode.final_positions(), &expert)?;
    let iou = iou(&episode.final_frame.mask, &frame.mask)?;
    let flat = foldsformer_sim::Cloth::new(&cloth, setup.sim.rest_height_m, setup.sim.total_mass_kg)?;
    let mut symmetric_mm = mean_mm;
    for sym in cloth_symmetries(&flat).iter().skip(1) {
        let variant = mapped_state(&flat, sym, &expert);
        symmetric_mm = symmetric_mm.min(mean_particle_distance_mm(episode.final_positions(), &variant)?);
    }
    let steps = episode.steps.len().max(1) as f64;
    Ok(CaseResult {
        case: case.clone(),
        mean_mm,
        symmetric_mm,
        iou,
        wrinkle_ratio: wrinkle_ratio(&episode.final_frame, &WrinkleConfig::default()),
        policy_ms_per_step: episode.steps.iter().map(|s| s.diagnostics.policy_ms).sum::<f64>() / steps,
        missed_grasps: episode.steps.iter().filter(|s| s.grasped.is_none()).count(),
    })
}

/// Runs the protocol on every case with `threads` workers (at least 1);
/// `make_policy` gives each worker its own policy. `on_done` hears of each
/// finished case (for progress bars).
pub fn evaluate(
    task: Task,
    make_policy: &(dyn Fn() -> Box<dyn Policy> + Sync),
    demonstration: &Demonstration,
    cases: &[EvalCase],
    setup: &Setup,
    threads: usize,
    on_done: &(dyn Fn(usize) + Sync),
) -> Result<Report, LabError> {
    evaluate_observed(task, make_policy, demonstration, cases, setup, threads, on_done, &|_| Box::new(NoObserver))
}

/// `evaluate`, with `observe(k)` watching the policy's episode of case k
/// (an archive, a stream). An interruption (`EpisodeObserver::stop`) ends
/// the evaluation with `LabError::Interrupted` once the running episodes end.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_observed(
    task: Task,
    make_policy: &(dyn Fn() -> Box<dyn Policy> + Sync),
    demonstration: &Demonstration,
    cases: &[EvalCase],
    setup: &Setup,
    threads: usize,
    on_done: &(dyn Fn(usize) + Sync),
    observe: &(dyn Fn(usize) -> Box<dyn EpisodeObserver> + Sync),
) -> Result<Report, LabError> {
    demonstration.validate()?;
    check_cases(task, cases, setup)?;
    // The episodes on a pool of `threads` workers, each taking the next
    // configuration until none is left (a worker's policy is made once and
    // kept across its episodes: its cache of the demonstration's encoding;
    // the output does not depend on it). Every worker runs one loop
    // (`broadcast`), so a worker waiting inside the network's parallel
    // products never starts another episode on top of its own.
    let next = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1).min(cases.len().max(1)))
        .build()
        .map_err(|e| LabError::Config { index: 0, why: format!("cannot start {threads} worker threads: {e}") })?;
    let (policy_name, reading) = {
        let p = make_policy();
        (p.name(), p.reading())
    };
    let results: Mutex<Vec<Option<Result<CaseResult, LabError>>>> =
        Mutex::new((0..cases.len()).map(|_| None).collect());
    pool.broadcast(|_| {
        let mut policy = make_policy();
        loop {
            let k = next.fetch_add(1, Ordering::SeqCst);
            if k >= cases.len() {
                break;
            }
            let mut observer = observe(k);
            let result = evaluate_case(task, &cases[k], policy.as_mut(), demonstration, setup, observer.as_mut());
            let interrupted = matches!(result, Err(LabError::Interrupted { .. }));
            if let Ok(mut r) = results.lock() {
                r[k] = Some(result);
            }
            on_done(k);
            if interrupted {
                next.store(cases.len(), Ordering::SeqCst);
                break;
            }
        }
    });
    let results = results.into_inner().map_err(|_| LabError::Config { index: 0, why: "a worker panicked".into() })?;
    let done = results.iter().filter(|r| matches!(r, Some(Ok(_)))).count();
    if results.iter().any(|r| matches!(r, Some(Err(LabError::Interrupted { .. })))) {
        return Err(LabError::Interrupted { steps: done });
    }
    let mut configs = Vec::with_capacity(cases.len());
    for (index, r) in results.into_iter().enumerate() {
        match r {
            Some(Ok(r)) => configs.push(r),
            Some(Err(e)) => return Err(LabError::Config { index, why: e.to_string() }),
            None => return Err(LabError::Config { index, why: "was not run".into() }),
        }
    }
    let n = configs.len() as f64;
    let mean = |f: &dyn Fn(&CaseResult) -> f64| configs.iter().map(f).sum::<f64>() / n;
    let mean_mm = mean(&|c| c.mean_mm);
    let std_mm = (configs.iter().map(|c| (c.mean_mm - mean_mm).powi(2)).sum::<f64>() / n).sqrt();
    Ok(Report {
        task,
        policy: policy_name,
        reading,
        mean_mm,
        std_mm,
        symmetric_mean_mm: mean(&|c| c.symmetric_mm),
        miou: mean(&|c| c.iou),
        wrinkle_ratio: mean(&|c| c.wrinkle_ratio),
        policy_ms_per_step: mean(&|c| c.policy_ms_per_step),
        configs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pose_set_covers_the_circle_and_sizes_wherever_the_cloth_is_in_view() {
        let setup = Setup::default();
        for task in Task::ALL {
            let cases = pose_cases(task);
            eprintln!("{task}: {} pose configurations, {} held out", cases.len(), pose_validation_cases(task).len());
            check_cases(task, &cases, &setup).unwrap();
            let rotations: std::collections::BTreeSet<i32> = cases.iter().map(|c| c.rotate_deg as i32).collect();
            assert_eq!(rotations.len(), 24, "{task}: every 15 deg");
            assert!(
                cases.iter().all(|c| c.seed >= 10_000),
                "{task}: seeds apart from the paper's and the validation's"
            );
            let held_out = pose_validation_cases(task);
            check_cases(task, &held_out, &setup).unwrap();
            assert!(held_out.iter().all(|v| cases.iter().all(|c| c.rotate_deg != v.rotate_deg)));
        }
        // Squares: 6 sizes; the largest fit near 0 deg modulo 90 only.
        let squares = pose_cases(Task::DoubleTriangle);
        let big: Vec<f32> =
            squares.iter().filter(|c| c.cloth == ClothShape::Square { n: 64 }).map(|c| c.rotate_deg).collect();
        assert!(!big.is_empty() && big.iter().all(|r| (r % 90.0).min(90.0 - r % 90.0) <= 15.0), "{big:?}");
        assert_eq!(squares.iter().filter(|c| c.cloth == ClothShape::Square { n: 44 }).count(), 24);
        let rects = pose_cases(Task::DoubleStraight);
        assert!(rects.contains(&EvalCase {
            cloth: ClothShape::Rect { nx: 44, ny: 39 },
            rotate_deg: 0.0,
            seed: 10_000
        }));
        assert_eq!(pose_cases(Task::TshirtFold).len(), 24);
    }

    #[test]
    fn a_cloth_outside_the_view_or_a_rotation_that_is_not_a_number_is_refused_by_name() {
        let setup = Setup::default();
        let ok = EvalCase { cloth: ClothShape::Square { n: 50 }, rotate_deg: 45.0, seed: 0 };
        let big = EvalCase { cloth: ClothShape::Square { n: 64 }, rotate_deg: 45.0, seed: 0 };
        let err = check_cases(Task::DoubleTriangle, &[ok.clone(), big], &setup).unwrap_err().to_string();
        assert!(err.contains("configuration 1") && err.contains("square:64") && err.contains("view"), "{err}");
        let nan = EvalCase { rotate_deg: f32::NAN, ..ok };
        let err = check_cases(Task::DoubleTriangle, &[nan], &setup).unwrap_err().to_string();
        assert!(err.contains("configuration 0") && err.contains("not a finite number"), "{err}");
    }
}
