//! Streams Foldsformer runs to Rerun (rerun 0.36.3): live to a viewer, to
//! an `.rrd` file, over gRPC, or to the bundled web viewer.
//!
//! - `Target` parses `--rerun off|save[:PATH]|spawn|connect[:URL]|serve`.
//! - `Streamer` opens a target for one command; each episode the command
//!   runs becomes its own recording in it, with the default blueprint.
//! - `RerunObserver` streams an episode as it runs (an `EpisodeObserver`),
//!   `replay` streams an archived one, `TrainingLog` a training run's losses.
//! - `paths` lists the entities and timelines (docs/LOOKING.md shows them).

pub mod blueprint;
pub use foldsformer_lab::colour;
pub mod episode;
pub mod error;
pub mod observer;
pub mod paths;
pub mod replay;
pub mod streamer;
pub mod target;
pub mod training;

pub use episode::{ActionView, EpisodeLog, Map, StreamConfig};
pub use error::StreamError;
pub use observer::RerunObserver;
pub use replay::{replay, replay_pair, trajectory};
pub use streamer::{APP_ID, Streamer, run_id};
pub use target::Target;
pub use training::TrainingLog;
