//! Episode archives: one MCAP file per episode, zstd-compressed chunks,
//! with Foxglove's well-known protobuf schemas for images, point clouds
//! and the camera (so Foxglove and Rerun show them), JSON-schema channels
//! for actions and metrics, and the run's configuration as MCAP metadata.
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/camera/calibration` | `foxglove.CameraCalibration` | the pinhole camera, once |
//! | `/camera/depth` | `foxglove.RawImage` `32FC1` | depth along the optical axis (m), every observation |
//! | `/camera/mask` | `foxglove.RawImage` `mono8` | cloth mask (255 on cloth) |
//! | `/camera/rgb` | `foxglove.RawImage` `rgb8` | shaded view |
//! | `/cloth/particles` | `foxglove.PointCloud` | particle positions (m, table frame `world`), float32 x y z |
//! | `/policy/pick_heatmap`, `/policy/place_heatmap` | `foxglove.RawImage` `mono8` | the policy's heatmaps (probability x 255), when it has them |
//! | `/policy/attention` | `foxglove.RawImage` `32FC1` | attention maps; `frame_id` names the map |
//! | `/actions` | JSON (`foldsformer.Action`) | step, pick and place pixels and table points, grasped particle |
//! | `/metrics` | JSON (`foldsformer.StepMetrics`) | per-step measures; written last in a step |
//! | `/capture/calibration`, `/capture/depth`, `/capture/mask` | as above | `act`'s real capture: its camera, depth (m), cloth mask |
//! | `/capture/answer` | JSON (`foldsformer.CaptureAnswer`) | `act`'s answer: pick and place in the capture and on the table |
//!
//! Log times are simulated time since the episode began (ns). Observation
//! k is the view before action k (observation M after the last one). A
//! step is complete once its `/metrics` message is written; each step ends
//! a chunk, so a file cut short still holds its completed steps. Metadata
//! `foldsformer.run` holds the run's configuration (`RunInfo`).

mod observer;
mod read;
mod write;

pub use observer::ArchiveObserver;
pub use read::{
    ArchivedCapture, ArchivedEpisode, ArchivedObservation, AttentionMap, Heatmap, Inspection, inspect, read_archive,
    read_archive_bytes,
};
pub use write::{ActionRecord, EpisodeArchive, RunInfo, write_act};

/// Topic names.
pub mod topics {
    /// Camera intrinsics.
    pub const CALIBRATION: &str = "/camera/calibration";
    /// Depth images.
    pub const DEPTH: &str = "/camera/depth";
    /// Cloth masks.
    pub const MASK: &str = "/camera/mask";
    /// Shaded colour images.
    pub const RGB: &str = "/camera/rgb";
    /// Particle positions.
    pub const PARTICLES: &str = "/cloth/particles";
    /// Pick heatmap.
    pub const PICK_HEATMAP: &str = "/policy/pick_heatmap";
    /// Place heatmap.
    pub const PLACE_HEATMAP: &str = "/policy/place_heatmap";
    /// Attention maps.
    pub const ATTENTION: &str = "/policy/attention";
    /// Actions.
    pub const ACTIONS: &str = "/actions";
    /// Step metrics.
    pub const METRICS: &str = "/metrics";
    /// The solver's state after each observation, beyond the particles
    /// (`foldsformer_sim::SolverState::to_bytes`; no schema): what
    /// continuing from an archived step needs to go on exactly.
    pub const SOLVER_STATE: &str = "/sim/solver_state";
    /// A real capture's camera (`act`).
    pub const CAPTURE_CALIBRATION: &str = "/capture/calibration";
    /// A real capture's depth (m).
    pub const CAPTURE_DEPTH: &str = "/capture/depth";
    /// A real capture's cloth mask.
    pub const CAPTURE_MASK: &str = "/capture/mask";
    /// `act`'s answer on a capture (JSON).
    pub const CAPTURE_ANSWER: &str = "/capture/answer";
}

/// The metadata record's name.
pub const RUN_METADATA: &str = "foldsformer.run";
