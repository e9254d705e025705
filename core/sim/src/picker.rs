//! The pick-and-place primitive of SPEC section 4 (SoftGym's picker).
//!
//! The picker starts above the pick point at `lift_height_m`. It grasps the
//! particle nearest its centre, held at `grasp_height_m`, within
//! `grasp_reach_m`; if there is none the action does nothing and no frame is
//! simulated. The descent to the grasp is not simulated: the picker does not
//! touch the cloth before it grasps and the cloth is at rest between actions.
//! Holding the particle with its offset to the picker preserved, it rises to
//! `lift_height_m`, moves across to above the place point, descends to
//! `grasp_height_m`, releases, and rises again, at `speed_mps` (SoftGym:
//! 5 mm per 10 ms frame). Then the cloth settles: frames run until no
//! particle moves faster than `settle_speed_mps` (but for
//! `settle_moving_fraction` of them), or `max_settle_frames` have passed.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::{SimError, finite};
use crate::sim::{Grasp, Sim};

/// How the picker moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PickPlaceConfig {
    /// Largest distance from the picker's centre to the grasped particle (m). Default 0.06125.
    pub grasp_reach_m: f32,
    /// Height of the picker's centre when it grasps and releases (m). Default 0.05.
    pub grasp_height_m: f32,
    /// Height of the picker's centre while it travels (m). Default 0.10.
    pub lift_height_m: f32,
    /// Picker speed (m/s). Default 0.5 (5 mm per 10 ms frame).
    pub speed_mps: f32,
    /// Settling: a particle still moves when its net motion over a window
    /// is faster than this (m/s). Default 0.02.
    pub settle_speed_mps: f32,
    /// The window over which settling motion is measured (frames). Default
    /// 10 (0.1 s): particles that jitter in place do not hold it up.
    pub settle_window_frames: u32,
    /// The cloth has settled when at most this fraction of its particles
    /// still moves. Default 0.01: a few particles on sharp fold lines and
    /// overhanging edges keep creeping at a few cm/s in our solver (see
    /// docs/ARCHITECTURE.md, known limits); they must not hold up every action.
    pub settle_moving_fraction: f32,
    /// Most frames spent settling after the picker has risen. Default 300 (3 s).
    pub max_settle_frames: u32,
}

impl Default for PickPlaceConfig {
    fn default() -> Self {
        Self {
            grasp_reach_m: 0.06125,
            grasp_height_m: 0.05,
            lift_height_m: 0.10,
            speed_mps: 0.5,
            settle_speed_mps: 0.02,
            settle_window_frames: 10,
            settle_moving_fraction: 0.01,
            max_settle_frames: 300,
        }
    }
}

impl PickPlaceConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SimError> {
        for (field, value) in [
            ("grasp_reach_m", self.grasp_reach_m),
            ("grasp_height_m", self.grasp_height_m),
            ("lift_height_m", self.lift_height_m),
            ("speed_mps", self.speed_mps),
            ("settle_speed_mps", self.settle_speed_mps),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SimError::InvalidConfig {
                    field,
                    value: value as f64,
                    why: "must be finite and greater than zero",
                });
            }
        }
        if self.speed_mps < 0.01 || self.speed_mps > 10.0 {
            return Err(SimError::InvalidConfig {
                field: "speed_mps",
                value: self.speed_mps as f64,
                why: "must be between 0.01 and 10 m/s",
            });
        }
        if self.max_settle_frames > 100_000 || self.settle_window_frames == 0 {
            return Err(SimError::InvalidConfig {
                field: "max_settle_frames",
                value: self.max_settle_frames as f64,
                why: "at most 100000 frames, with a settle window of at least 1 frame",
            });
        }
        if !(0.0..=1.0).contains(&self.settle_moving_fraction) {
            return Err(SimError::InvalidConfig {
                field: "settle_moving_fraction",
                value: self.settle_moving_fraction as f64,
                why: "must be between 0 and 1",
            });
        }
        if self.lift_height_m < self.grasp_height_m {
            return Err(SimError::InvalidConfig {
                field: "lift_height_m",
                value: self.lift_height_m as f64,
                why: "must be at least grasp_height_m",
            });
        }
        if self.lift_height_m > 0.6 {
            return Err(SimError::InvalidConfig {
                field: "lift_height_m",
                value: self.lift_height_m as f64,
                why: "must stay below the camera (at most 0.6 m)",
            });
        }
        Ok(())
    }
}

/// One pick-and-place, on the table plane (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PickPlace {
    /// Where the picker descends (x, y) (m).
    pub pick_m: [f32; 2],
    /// Where it releases (x, y) (m).
    pub place_m: [f32; 2],
}

impl PickPlace {
    /// An action in world coordinates.
    pub fn new(pick: Vector2<f32>, place: Vector2<f32>) -> Self {
        Self { pick_m: [pick.x, pick.y], place_m: [place.x, place.y] }
    }

    /// An action given in pixels, back-projected through the depth image
    /// (SPEC section 9). Both pixels must lie inside the image.
    pub fn from_pixels(
        camera: &Camera,
        depth_m: &[f32],
        pick_px: Vector2<f32>,
        place_px: Vector2<f32>,
    ) -> Result<Self, SimError> {
        let pick = camera.world_from_pixel_depth(pick_px, depth_m)?;
        let place = camera.world_from_pixel_depth(place_px, depth_m)?;
        Ok(Self::new(pick.xy(), place.xy()))
    }

    fn check(&self) -> Result<(), SimError> {
        finite("pick x (m)", self.pick_m[0] as f64)?;
        finite("pick y (m)", self.pick_m[1] as f64)?;
        finite("place x (m)", self.place_m[0] as f64)?;
        finite("place y (m)", self.place_m[1] as f64)?;
        for (what, v) in [("pick", self.pick_m), ("place", self.place_m)] {
            if v[0].abs() > 10.0 || v[1].abs() > 10.0 {
                return Err(SimError::InvalidConfig {
                    field: what,
                    value: v[0].abs().max(v[1].abs()) as f64,
                    why: "must lie within 10 m of the table's centre",
                });
            }
        }
        Ok(())
    }
}

/// What a pick-and-place did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PickPlaceReport {
    /// The grasped particle, or `None` when nothing was within reach (then nothing moved).
    pub grasped: Option<usize>,
    /// Frames simulated, settling included.
    pub frames: u32,
    /// Frames spent settling after the picker rose.
    pub settle_frames: u32,
    /// Whether the cloth settled before `max_settle_frames`.
    pub settled: bool,
    /// Where the grasped particle was released (m).
    pub released_at_m: Option<[f32; 3]>,
}

/// Where the picker is during a frame, for animations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PickerFrame {
    /// Picker centre at the end of the frame (m).
    pub picker_m: Vector3<f32>,
    /// Whether it holds a particle.
    pub holding: bool,
}

/// Runs one pick-and-place.
pub fn pick_and_place(sim: &mut Sim, action: &PickPlace, cfg: &PickPlaceConfig) -> Result<PickPlaceReport, SimError> {
    pick_and_place_with(sim, action, cfg, |_, _| {})
}

/// Runs one pick-and-place, calling `on_frame` after every simulated frame.
pub fn pick_and_place_with(
    sim: &mut Sim,
    action: &PickPlace,
    cfg: &PickPlaceConfig,
    mut on_frame: impl FnMut(&Sim, PickerFrame),
) -> Result<PickPlaceReport, SimError> {
    cfg.validate()?;
    action.check()?;
    let pick = Vector3::new(action.pick_m[0], action.pick_m[1], cfg.grasp_height_m);
    let place = Vector3::new(action.place_m[0], action.place_m[1], cfg.grasp_height_m);
    let Some(particle) = nearest_within(sim, pick, cfg.grasp_reach_m) else {
        return Ok(PickPlaceReport { grasped: None, frames: 0, settle_frames: 0, settled: true, released_at_m: None });
    };
    let offset = sim.cloth().positions[particle] - pick;
    let lift = Vector3::new(0.0, 0.0, cfg.lift_height_m - cfg.grasp_height_m);
    let path = [pick, pick + lift, place + lift, place];
    let step = cfg.speed_mps * sim.config().frame_dt_s;
    let mut frames = 0u32;
    let mut held = sim.cloth().positions[particle];
    for target in follow(&path, step) {
        let mut to = target + offset;
        to.z = to.z.max(resting_height(sim, particle, to));
        sim.step_frame(Some(Grasp { particle, from_m: held, to_m: to }));
        held = to;
        frames += 1;
        on_frame(sim, PickerFrame { picker_m: target, holding: true });
    }
    let released = sim.cloth().positions[particle];
    // Release, rise, then settle. Settling is judged on the net motion over
    // windows of `settle_window_frames`: a particle jittering in place does
    // not count, one still sliding does.
    let mut snapshot = sim.cloth().positions.clone();
    let mut since = 0u32;
    for target in follow(&[place, place + lift], step) {
        sim.step_frame(None);
        frames += 1;
        since += 1;
        on_frame(sim, PickerFrame { picker_m: target, holding: false });
    }
    let allowed = (cfg.settle_moving_fraction * sim.cloth().len() as f32).floor() as usize;
    let frame_dt_s = sim.config().frame_dt_s;
    let moving = |sim: &Sim, snapshot: &[Vector3<f32>], since: u32| {
        let reach = cfg.settle_speed_mps * frame_dt_s * since as f32;
        sim.cloth().positions.iter().zip(snapshot).filter(|(p, q)| (*p - *q).norm() > reach).count()
    };
    let mut settled = moving(sim, &snapshot, since) <= allowed;
    let mut settle_frames = 0;
    while !settled && settle_frames < cfg.max_settle_frames {
        if since >= cfg.settle_window_frames.max(1) {
            snapshot.copy_from_slice(&sim.cloth().positions);
            since = 0;
        }
        sim.step_frame(None);
        settle_frames += 1;
        frames += 1;
        since += 1;
        on_frame(sim, PickerFrame { picker_m: place + lift, holding: false });
        if since >= cfg.settle_window_frames.max(1) {
            settled = moving(sim, &snapshot, since) <= allowed;
        }
    }
    Ok(PickPlaceReport {
        grasped: Some(particle),
        frames,
        settle_frames,
        settled,
        released_at_m: Some([released.x, released.y, released.z]),
    })
}

/// The lowest height at which the held particle, at `to`'s (x, y), rests on
/// the cloth beneath it instead of pushing into it: the held particle does
/// not plough through the layers below as the picker descends (a real
/// gripper presses on them too). Particles close enough to the held one
/// along the cloth to hang from it do not count.
fn resting_height(sim: &Sim, held: usize, to: Vector3<f32>) -> f32 {
    let cfg = sim.config();
    let d = cfg.contact_distance_m;
    let cloth = sim.cloth();
    let rest = cloth.rest_xy();
    let mut z = cfg.rest_height_m;
    for (k, p) in cloth.positions.iter().enumerate() {
        if k == held {
            continue;
        }
        let h2 = (p.xy() - to.xy()).norm_squared();
        // Cloth hanging from the held particle is no support: a particle
        // within reach of it along the cloth may simply hang below it.
        let along = (rest[k] - rest[held]).norm();
        if h2 < d * d && along > (to.z - p.z).abs() + 2.0 * d {
            z = z.max(p.z + (d * d - h2).sqrt());
        }
    }
    z
}

/// The particle nearest `center` within `reach` (lowest index on ties).
fn nearest_within(sim: &Sim, center: Vector3<f32>, reach: f32) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (k, p) in sim.cloth().positions.iter().enumerate() {
        let d2 = (p - center).norm_squared();
        if d2 <= reach * reach && best.is_none_or(|(_, b)| d2 < b) {
            best = Some((k, d2));
        }
    }
    best.map(|(k, _)| k)
}

/// The picker's position at the end of each frame along a polyline, moving
/// `step` per frame; the last frame ends exactly at the last point.
fn follow(path: &[Vector3<f32>], step: f32) -> Vec<Vector3<f32>> {
    let lengths: Vec<f32> = path.windows(2).map(|s| (s[1] - s[0]).norm()).collect();
    let total: f32 = lengths.iter().sum();
    let frames = (total / step).ceil().max(1.0) as usize;
    (1..=frames)
        .map(|f| {
            let mut s = (f as f32 * step).min(total);
            for (k, &l) in lengths.iter().enumerate() {
                if s <= l || k == lengths.len() - 1 {
                    let t = if l > 0.0 { (s / l).min(1.0) } else { 1.0 };
                    return path[k].lerp(&path[k + 1], t);
                }
                s -= l;
            }
            path[path.len() - 1]
        })
        .collect()
}

/// A pick-and-place in continuous pixel coordinates, as the CLI's
/// `--action U,V:U,V` gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PixelAction {
    /// Pick pixel (u = column, v = row).
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
}

impl PixelAction {
    /// The pick pixel as a vector.
    pub fn pick(&self) -> Vector2<f32> {
        Vector2::new(self.pick_px[0], self.pick_px[1])
    }

    /// The place pixel as a vector.
    pub fn place(&self) -> Vector2<f32> {
        Vector2::new(self.place_px[0], self.place_px[1])
    }
}

impl std::str::FromStr for PixelAction {
    type Err = SimError;

    /// Reads `U,V:U,V` (pick, then place; pixels, decimals allowed).
    fn from_str(s: &str) -> Result<Self, SimError> {
        let err = |why: &str| SimError::Parse {
            what: "an action",
            input: s.to_string(),
            why: format!("{why}; write PICK_U,PICK_V:PLACE_U,PLACE_V in pixels, for example 30,30:190,190"),
        };
        let (a, b) = s.split_once(':').ok_or_else(|| err("no ':' between pick and place"))?;
        let point = |t: &str| -> Result<[f32; 2], SimError> {
            let (u, v) = t.split_once(',').ok_or_else(|| err(&format!("{t:?} is not U,V")))?;
            let num = |x: &str| -> Result<f32, SimError> {
                let x: f32 = x.trim().parse().map_err(|_| err(&format!("{x:?} is not a number")))?;
                if x.is_finite() { Ok(x) } else { Err(err(&format!("{x} is not a finite number"))) }
            };
            Ok([num(u)?, num(v)?])
        };
        Ok(Self { pick_px: point(a)?, place_px: point(b)? })
    }
}
