//! What joins the simulator and the policies: the `Policy` trait and the
//! policies that need no network, general demonstrations, episodes, the
//! evaluation protocol. No files: `foldsformer-record` reads and writes them.
//!
//! ```
//! use foldsformer_lab::{Demonstration, EvalCase, Setup, evaluate, policies::Oracle};
//! use foldsformer_sim::{ClothShape, Task};
//!
//! let setup = Setup::default();
//! let task = Task::DoubleTriangle;
//! let demo = Demonstration::record(task, &foldsformer_sim::ClothSpec::square(20), &setup.sim, &setup.pick, setup.camera)?;
//! let cases = [EvalCase { cloth: ClothShape::Square { n: 18 }, rotate_deg: 30.0, seed: 0 }];
//! let report = evaluate(task, &|| Box::new(Oracle::default()), &demo, &cases, &setup, 1, &|_| {})?;
//! assert_eq!(report.mean_mm, 0.0);
//! # Ok::<(), foldsformer_lab::LabError>(())
//! ```

pub mod attention;
pub mod capture;
pub mod colour;
pub mod compare;
pub mod datagen;
pub mod demonstration;
pub mod episode;
pub mod error;
pub mod eval;
pub mod on_policy;
pub mod policies;
pub mod policy;
pub mod reading;
pub mod recipe;
pub mod scene;
pub mod select;
pub mod steps;
pub mod symmetry;

pub use attention::{AttentionWeights, BlockWeights, Head};
pub use capture::{
    Capture, CaptureAnswer, CaptureConfig, CapturePoint, CapturePolicy, Rectified, SensorNoise, TablePlane, fit_table,
    mask_from_colour, rectify, rectify_in, table_frame,
};
pub use compare::{
    Band, Generalisation, POSE_SIZE_BANDS, Paired, RotationRow, by_rotation, by_rotation_band, by_size_band,
    generalisation, paired,
};
pub use demonstration::{DemoAction, Demonstration};
pub use episode::{
    Episode, EpisodeConfig, EpisodeObserver, NoObserver, Observers, Setup, StepMetrics, StepRecord, expert_final,
    expert_states, run_episode, run_episode_observed,
};
pub use error::{LabError, ObserverError};
pub use eval::{
    CASE_SETS, CaseResult, EvalCase, Report, check_cases, evaluate, evaluate_observed, named_cases, paper_cases,
    pose_cases, pose_validation_cases, validation_cases,
};
pub use policy::{Decision, Diagnostics, NamedMap, Observation, Policy, StepContext};
pub use reading::{Place, Reading, Views};
pub use scene::{Act, Scene};
pub use select::{Ranked, rank};
pub use steps::{OUT_OF_ORDER_MARGIN_MM, OutOfOrder, StepComparison, StepRow, by_step};
