//! Pose-canonical labels: which particle a demonstrator calls corner 0.
//!
//! A square grid turned by 90 deg, or a rectangle turned by 180, gives the
//! camera the same picture while every particle label has moved to another
//! corner. A demonstrator that acts on labels (SPEC section 5: "corner 2
//! onto corner 1") then answers one picture with several actions. The
//! pose-canonical labelling removes that: it relabels the cloth by the
//! symmetry that brings its rotation into one fixed window as wide as the
//! symmetry's period, centred on 22.5 deg so that it holds the protocol's
//! 0 to 60 deg (squares: [-22.5, 67.5), rectangles: [-67.5, 112.5),
//! garments, which have no rotational symmetry: [-157.5, 202.5)). Inside
//! the window the labels are the particles' own, so on the paper's
//! configurations the canonical demonstrator is the label-based one.
//!
//! Why 22.5 and not 30 (the middle of 0 to 60): at the window's edge one
//! picture is two poses a period apart, and a policy that reads the picture
//! cannot tell which side of the edge it is on; centred on 30, the edge
//! (75 deg) lies on the 15 deg grid of the `pose` configurations and of
//! most people's test angles. At 22.5 the edge (67.5 deg) lies between,
//! 7.5 deg past the protocol's largest rotation.
//!
//! ```
//! use foldsformer_sim::pose::CanonicalPose;
//! use foldsformer_sim::ClothShape;
//!
//! let pose = CanonicalPose::of(&ClothShape::Square { n: 50 }, -30.0);
//! assert_eq!((pose.turns, pose.canonical_deg), (-1, 60.0));
//! ```

use serde::{Deserialize, Serialize};

use crate::cloth::{ClothShape, GridDims};

/// The centre of every canonical window (deg); see the module's notes.
pub const WINDOW_CENTRE_DEG: f32 = 22.5;

/// Which particles a demonstrator calls corner 0, 1, ... (SPEC section 5).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Labelling {
    /// Relabelled into the canonical window first (this module): the same
    /// picture always gets the same action. The default.
    #[default]
    PoseCanonical,
    /// The particles' own labels, whatever the rotation: the demonstrator
    /// of the first releases, which training had to keep to a 90 deg window.
    Particles,
}

impl Labelling {
    /// The name used on the command line and in files.
    pub fn name(&self) -> &'static str {
        match self {
            Labelling::PoseCanonical => "pose-canonical",
            Labelling::Particles => "particles",
        }
    }
}

impl std::str::FromStr for Labelling {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "pose-canonical" => Ok(Labelling::PoseCanonical),
            "particles" => Ok(Labelling::Particles),
            other => Err(format!("labels {other:?}: use pose-canonical or particles")),
        }
    }
}

impl std::fmt::Display for Labelling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where a rotation lands in its shape's canonical window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CanonicalPose {
    /// The rotational symmetry's period (deg): 90 for squares, 180 for
    /// rectangles, 360 for garments.
    pub period_deg: f32,
    /// Periods subtracted from the rotation to reach the window.
    pub turns: i32,
    /// The rotation in the window (deg): `rotate_deg - turns * period_deg`.
    pub canonical_deg: f32,
}

impl CanonicalPose {
    /// The canonical pose of a cloth of `shape` rotated by `rotate_deg`
    /// (finite; a non-finite rotation lands nowhere and gives 0 turns).
    pub fn of(shape: &ClothShape, rotate_deg: f32) -> Self {
        let period_deg = period_deg(shape);
        let [lo, _] = window_deg(shape);
        let turns = ((rotate_deg - lo) / period_deg).floor();
        let turns = if turns.is_finite() { turns as i32 } else { 0 };
        Self { period_deg, turns, canonical_deg: rotate_deg - turns as f32 * period_deg }
    }

    /// Quarter turns (clockwise seen from above) that take a canonical
    /// label's rest position to the particle that lies there, 0 to 3.
    fn quarter_turns(&self) -> usize {
        let quarters = (self.period_deg / 90.0).round() as i64 * self.turns as i64;
        quarters.rem_euclid(4) as usize
    }

    /// The particle that the canonical labelling calls grid cell (x, y).
    ///
    /// A particle's table position is its rest position rotated by the
    /// cloth's rotation; the canonical label (x, y) names the particle at
    /// the table position where a cloth at `canonical_deg` has its (x, y):
    /// the rest position of (x, y) rotated back by `turns` periods.
    pub fn particle(&self, dims: GridDims, x: usize, y: usize) -> usize {
        let (last_x, last_y) = (dims.nx - 1, dims.ny - 1);
        let (x, y) = (x.min(last_x), y.min(last_y));
        // A rest position rotated by -90 deg about the centre: (u, v) -> (v, -u);
        // by 180: (-u, -v). A quarter turn maps only a square's grid onto
        // itself, and only a square's period is a quarter turn.
        let (x, y) = match self.quarter_turns() {
            0 => (x, y),
            1 => (y, last_x - x),
            2 => (last_x - x, last_y - y),
            _ => (last_y - y, x),
        };
        dims.index(x.min(last_x), y.min(last_y))
    }
}

/// The rotational symmetry's period of a shape (deg).
pub fn period_deg(shape: &ClothShape) -> f32 {
    match shape {
        ClothShape::Square { .. } => 90.0,
        ClothShape::Rect { nx, ny } if nx == ny => 90.0,
        ClothShape::Rect { .. } => 180.0,
        ClothShape::Garment { .. } => 360.0,
    }
}

/// The canonical window [lo, hi) of a shape (deg), centred on `WINDOW_CENTRE_DEG`.
pub fn window_deg(shape: &ClothShape) -> [f32; 2] {
    let half = period_deg(shape) / 2.0;
    [WINDOW_CENTRE_DEG - half, WINDOW_CENTRE_DEG + half]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::{Cloth, ClothSpec};

    #[test]
    fn rotations_land_in_the_window_and_the_protocols_stay_put() {
        let sq = ClothShape::Square { n: 50 };
        let rect = ClothShape::Rect { nx: 55, ny: 44 };
        for deg in [0.0, 30.0, 45.0, 60.0, -22.5, 67.4] {
            assert_eq!(CanonicalPose::of(&sq, deg).turns, 0, "{deg}");
            assert_eq!(CanonicalPose::of(&rect, deg).turns, 0, "{deg}");
        }
        assert_eq!(CanonicalPose::of(&sq, 67.5).canonical_deg, -22.5);
        assert_eq!(CanonicalPose::of(&sq, 75.0).canonical_deg, -15.0);
        assert_eq!(CanonicalPose::of(&sq, 90.0).canonical_deg, 0.0);
        assert_eq!(CanonicalPose::of(&sq, -180.0).canonical_deg, 0.0);
        assert_eq!(CanonicalPose::of(&rect, 135.0).canonical_deg, -45.0);
        assert_eq!(CanonicalPose::of(&rect, 112.5).canonical_deg, -67.5);
        assert_eq!(CanonicalPose::of(&rect, -90.0).canonical_deg, 90.0);
        let garment = ClothShape::Garment { garment: crate::Garment::TShirt };
        assert_eq!(CanonicalPose::of(&garment, 200.0).turns, 0);
        assert_eq!(CanonicalPose::of(&garment, 210.0).canonical_deg, -150.0);
        assert_eq!(CanonicalPose::of(&garment, 400.0).canonical_deg, 40.0);
        assert_eq!(CanonicalPose::of(&sq, f32::NAN).turns, 0);
    }

    /// The canonical label's particle lies where the canonical cloth has
    /// that label, for every label of a square and a rectangle.
    #[test]
    fn a_canonical_label_names_the_particle_at_its_canonical_place() {
        for (spec, deg) in [
            (ClothSpec::square(7), -30.0),
            (ClothSpec::square(6), 100.0),
            (ClothSpec::square(6), 250.0),
            (ClothSpec::rect(7, 4), 135.0),
            (ClothSpec::rect(6, 5), -170.0),
        ] {
            let spec = spec.rotated(deg);
            let pose = CanonicalPose::of(&spec.shape, deg);
            let actual = Cloth::new(&spec, 0.01, 0.1).unwrap();
            let canonical = Cloth::new(&spec.clone().rotated(pose.canonical_deg), 0.01, 0.1).unwrap();
            let dims = actual.grid().unwrap();
            for y in 0..dims.ny {
                for x in 0..dims.nx {
                    let here = canonical.positions[dims.index(x, y)];
                    let there = actual.positions[pose.particle(dims, x, y)];
                    assert!((here - there).norm() < 1e-5, "{spec:?} label ({x}, {y}): {here} vs {there}");
                }
            }
        }
    }
}
