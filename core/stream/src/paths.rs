//! Entity paths, as the user guide (docs/LOOKING.md) lists them.

/// Particles (Points3D), coloured by distance to the expert when known,
/// by height otherwise.
pub const PARTICLES: &str = "world/cloth/particles";
/// The cloth surface (Mesh3D).
pub const MESH: &str = "world/cloth/mesh";
/// Pick-to-place arrows on the table (Arrows3D).
pub const WORLD_ACTIONS: &str = "world/actions";
/// The picker during the motion (Points3D).
pub const PICKER: &str = "world/picker";
/// The camera's frustum in the world (LineStrips3D).
pub const WORLD_CAMERA: &str = "world/camera";
/// The part of the table the camera sees (Mesh3D).
pub const TABLE: &str = "world/table";
/// The camera's pinhole (Pinhole), parent of its images.
pub const CAMERA: &str = "camera";
/// What the camera sees (DepthImage, m).
pub const DEPTH: &str = "camera/depth";
/// Pick-to-place arrows in pixels (Arrows2D).
pub const CAMERA_ACTIONS: &str = "camera/actions";
/// The pick heatmap (Image, RGBA over the observation's depth at
/// `policy/pick_heatmap/observation`).
pub const PICK_HEATMAP: &str = "policy/pick_heatmap";
/// The place heatmap.
pub const PLACE_HEATMAP: &str = "policy/place_heatmap";
/// Attention maps, one entity per map: `policy/attention/NAME`.
pub const ATTENTION: &str = "policy/attention";
/// Scalars: `metrics/NAME`.
pub const METRICS: &str = "metrics";
/// TextLog.
pub const LOG: &str = "log";

/// The step timeline: observation k and action k are at step k.
pub const STEP: &str = "step";
/// Simulated time since the episode began (s).
pub const SIM_TIME: &str = "sim_time";
/// The optimiser step, for training curves.
pub const TRAIN_STEP: &str = "train_step";
