//! The one error type of the lab crate.

use foldsformer_sim::SimError;
use thiserror::Error;

/// What can go wrong running policies, episodes and evaluations.
#[derive(Debug, Error)]
pub enum LabError {
    /// The simulator refused an input.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A policy could not act.
    #[error("policy {policy} at step {step}: {why}")]
    Policy {
        /// The policy's name.
        policy: String,
        /// The step (0-based).
        step: usize,
        /// What went wrong.
        why: String,
    },
    /// A demonstration does not fit the task or the camera.
    #[error("demonstration: {0}")]
    Demonstration(String),
    /// Whoever watched an episode (an archive, a stream) failed.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// The run was interrupted (Ctrl-C) after the completed steps.
    #[error("interrupted after {steps} steps")]
    Interrupted {
        /// Steps completed.
        steps: usize,
    },
    /// A recipe file is unusable (`recipe`).
    #[error("{0}")]
    Recipe(String),
    /// Two evaluation reports cannot be compared.
    #[error("{0}")]
    Compare(String),
    /// A depth capture cannot be turned into the network's view (`capture`).
    #[error("{what}: {why}")]
    Capture {
        /// What is at fault: "the capture", "the mask", "the table plane", ...
        what: &'static str,
        /// What is wrong and what to do.
        why: String,
    },
    /// An evaluation configuration is unusable.
    #[error("configuration {index}: {why}")]
    Config {
        /// Its position in the list (0-based).
        index: usize,
        /// What is wrong.
        why: String,
    },
}

/// Why an episode's observer (its archive, its Rerun stream, the
/// demonstrator relabelling its states) failed; the episode ends with it.
#[derive(Debug, Error)]
#[error("{observer}: {source}")]
pub struct ObserverError {
    /// Which observer: `archive`, `rerun`, `relabel`, ...
    pub observer: &'static str,
    /// What went wrong.
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

impl ObserverError {
    /// `observer` failed because of `source` (an error, or a message).
    pub fn new(observer: &'static str, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Self { observer, source: source.into() }
    }
}
