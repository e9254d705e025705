//! Training Foldsformer (SPEC sections 6 and 8): samples cut from
//! trajectories, augmentation and Gaussian targets, BCE, Adam, and
//! checkpoints that resume exactly.

pub mod adam;
pub mod augment;
pub mod average;
pub mod checkpoint;
pub mod config;
pub mod resample;
pub mod rng;
pub mod samples;
pub mod trainer;

pub use checkpoint::{EpochRecord, StepRecord, TrainState};
pub use config::{DataConfig, ExpertDemo, ModelSpec, OptimizerConfig, Preset, TrainConfig};
pub use samples::{Label, Sample, Subgoals, TrainTrajectory, TrainingSet};
pub use trainer::{Outcome, StepReport, TrainHooks, Trainer};
