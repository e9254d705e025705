//! How a network's heatmaps are read (`--place`, `--views`): the paper's
//! reading is the default; the others are ours. Stored in every report of a
//! network (`Report::reading`) so that a reading is a field, not a suffix of
//! the policy's name to parse back.

use std::fmt;
use std::str::FromStr;

use foldsformer_policy::{FoldsformerConfig, Motion, patch_views, tta_views, wide_views};
use foldsformer_sim::cloth::DEFAULT_SPACING_M;
use foldsformer_sim::pose::{CanonicalPose, window_deg};
use foldsformer_sim::{Camera, ClothShape, SimConfig};
use serde::{Deserialize, Serialize};

use crate::policies::PlaceRule;

/// Where a network's place may go, and whether its peak is read to a
/// fraction of a pixel (`--place`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Place {
    /// The place heatmap's maximum anywhere (the paper's).
    #[default]
    Anywhere,
    /// Its maximum over the cloth (ours; docs/RESULTS.md#limit-place-edge).
    OnCloth,
    /// Anywhere, the peak read to a fraction of a pixel (ours; docs/RESULTS.md#limit-subpixel).
    AnywhereSubpixel,
    /// On the cloth, to a fraction of a pixel (ours).
    OnClothSubpixel,
}

/// Which views of the observation a network reads, their heatmaps averaged (`--views`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Views {
    /// The image as it is (the paper's).
    #[default]
    One,
    /// Nine views, turned and shifted as in training (ours).
    Tta,
    /// Nine views shifted 8 px at 224 (ours; docs/RESULTS.md#limit-views).
    Wide,
    /// Sixteen views shifted by quarters of a patch (ours).
    Patch,
    /// One view, turned a quarter where the cloth's long side lies outside
    /// the canonical window (ours; `quarter_turn`, docs/RESULTS.md#generalisation).
    Quarter,
    /// One view, turned and zoomed into the paper's rotations and sizes
    /// where the cloth lies outside them (ours; `canonical_motion`,
    /// docs/RESULTS.md#generalisation).
    Canonical,
}

/// A network's reading: its place rule and its views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reading {
    /// Where the place goes.
    #[serde(default)]
    pub place: Place,
    /// Which views are read.
    #[serde(default)]
    pub views: Views,
}

impl Place {
    /// Every rule, by its command-line name.
    pub const ALL: [(Place, &'static str); 4] = [
        (Place::Anywhere, "anywhere"),
        (Place::OnCloth, "on-cloth"),
        (Place::AnywhereSubpixel, "anywhere-subpixel"),
        (Place::OnClothSubpixel, "on-cloth-subpixel"),
    ];

    /// Where the place heatmap's maximum is taken.
    pub fn rule(self) -> PlaceRule {
        match self {
            Place::Anywhere | Place::AnywhereSubpixel => PlaceRule::Anywhere,
            Place::OnCloth | Place::OnClothSubpixel => PlaceRule::OnCloth,
        }
    }

    /// Whether that maximum is then read to a fraction of a pixel.
    pub fn subpixel(self) -> bool {
        matches!(self, Place::AnywhereSubpixel | Place::OnClothSubpixel)
    }

    /// What a run's header line gets: nothing for the paper's rule.
    pub fn described(self) -> &'static str {
        match self {
            Place::Anywhere => "",
            Place::OnCloth => ", place on the cloth (--place on-cloth)",
            Place::AnywhereSubpixel => ", place to a fraction of a pixel (--place anywhere-subpixel)",
            Place::OnClothSubpixel => ", place on the cloth to a fraction of a pixel (--place on-cloth-subpixel)",
        }
    }

    /// What a policy's name gets: nothing for the paper's rule.
    pub fn suffix(self) -> &'static str {
        match self {
            Place::Anywhere => "",
            Place::OnCloth => "+place-on-cloth",
            Place::AnywhereSubpixel => "+place-subpixel",
            Place::OnClothSubpixel => "+place-on-cloth-subpixel",
        }
    }
}

impl Views {
    /// Every set of views, by its command-line name.
    pub const ALL: [(Views, &'static str); 6] = [
        (Views::One, "one"),
        (Views::Tta, "tta"),
        (Views::Wide, "wide"),
        (Views::Patch, "patch"),
        (Views::Quarter, "quarter"),
        (Views::Canonical, "canonical"),
    ];

    /// The motions of the observation these views are, for the network of
    /// `cfg` (`Quarter`'s and `Canonical`'s are chosen per episode: the
    /// identity here, `episode_motion` there).
    pub fn motions(self, cfg: &FoldsformerConfig) -> Vec<Motion> {
        match self {
            Views::One | Views::Quarter | Views::Canonical => vec![Motion::IDENTITY],
            Views::Tta => tta_views(cfg.img_px),
            Views::Wide => wide_views(cfg.img_px),
            Views::Patch => patch_views(cfg.patch_px),
        }
    }

    /// What a run's header line gets: nothing for the paper's one view.
    pub fn described(self) -> &'static str {
        match self {
            Views::One => "",
            Views::Tta => ", nine views of the observation averaged (--views tta)",
            Views::Wide => ", nine views of the observation, shifted further, averaged (--views wide)",
            Views::Patch => {
                ", sixteen views of the observation, shifted by quarters of a patch, averaged (--views patch)"
            }
            Views::Quarter => {
                ", the observation turned a quarter where a long side lies outside the window (--views quarter)"
            }
            Views::Canonical => {
                ", the observation turned and zoomed into the paper's rotations and sizes (--views canonical)"
            }
        }
    }

    /// Whether this reading chooses a motion on an episode's first view and
    /// keeps it to its end (`episode_motion`): `quarter` and `canonical`.
    pub fn keeps_a_motion(self) -> bool {
        matches!(self, Views::Quarter | Views::Canonical)
    }

    /// The motion of the observation that this reading keeps for a whole
    /// episode, chosen on its first view (`mask`, `width_px` square, the
    /// flat cloth; at the camera's pixels): `None` for the readings whose
    /// views do not depend on the cloth.
    pub fn episode_motion(self, mask: &[bool], width_px: usize) -> Option<Motion> {
        match self {
            Views::Quarter => Some(quarter_turn(mask, width_px)),
            Views::Canonical => Some(canonical_motion(mask, width_px)),
            Views::One | Views::Tta | Views::Wide | Views::Patch => None,
        }
    }

    /// What a policy's name gets: nothing for the paper's one view.
    pub fn suffix(self) -> &'static str {
        match self {
            Views::One => "",
            Views::Tta => "+views-tta",
            Views::Wide => "+views-wide",
            Views::Patch => "+views-patch",
            Views::Quarter => "+views-quarter",
            Views::Canonical => "+views-canonical",
        }
    }
}

/// Second moments' axes closer than this ratio (the larger over the
/// smaller) read as no long side: a square's are 1, the paper's rectangles'
/// at least 1.27 (sides 0.88 to 1 of each other, squared).
pub const LONG_SIDE_RATIO: f64 = 1.1;

/// `--views quarter`'s turn for a flat cloth seen as `mask` (`width_px`
/// square, the camera's): the motion of the observation that brings its long
/// side into the canonical window the network was trained in, or the
/// identity where it already lies there, or where the cloth has no long
/// side (a square; its picture is the same a quarter turn on).
///
/// The long side's angle is that of the mask's major axis (second moments;
/// degrees from the image's columns towards its rows, as `Motion` and the
/// cloth's rotation turn: a rectangle at rotation r has its long side, along
/// x, at r modulo 180). The network's window is the squares' canonical one,
/// [-22.5, 67.5) deg (`foldsformer_sim::pose`), which holds the paper's 0 to
/// 60 deg: on the paper's configurations nothing turns. The pose-canonical
/// demonstrator reads a rectangle in [-67.5, 112.5) by its labels there;
/// one in [67.5, 112.5) of that is turned back a quarter (-90 deg), one in
/// [-67.5, -22.5) on a quarter (+90), each into the network's window with
/// the demonstrator's labels, so the turned picture's action, turned back,
/// is the demonstrator's. (The two turns give the same picture; their
/// actions are half a turn apart, the fold one way or the other.)
pub fn quarter_turn(mask: &[bool], width_px: usize) -> Motion {
    match MaskMoments::of(mask, width_px).and_then(|m| m.quarter()) {
        Some((deg, _)) if deg != 0.0 => Motion::turn(deg),
        _ => Motion::IDENTITY,
    }
}

/// A flat cloth's mask, measured: its pixel count, centroid and second
/// moments (px, columns then rows, about the centroid, summed).
struct MaskMoments {
    n: f64,
    centre: [f64; 2],
    uu: f64,
    vv: f64,
    uv: f64,
    /// The sum of (du + i dv)^4: a square's corners show in its phase.
    fourth: [f64; 2],
}

impl MaskMoments {
    /// `None` for fewer than 3 cloth pixels.
    fn of(mask: &[bool], width_px: usize) -> Option<Self> {
        let (mut n, mut su, mut sv) = (0f64, 0f64, 0f64);
        for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            n += 1.0;
            su += (i % width_px) as f64;
            sv += (i / width_px) as f64;
        }
        if n < 3.0 {
            return None;
        }
        let (cu, cv) = (su / n, sv / n);
        let (mut uu, mut vv, mut uv) = (0f64, 0f64, 0f64);
        let mut fourth = [0f64; 2];
        for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            let (du, dv) = ((i % width_px) as f64 - cu, (i / width_px) as f64 - cv);
            uu += du * du;
            vv += dv * dv;
            uv += du * dv;
            // (du + i dv)^2 squared.
            let (re2, im2) = (du * du - dv * dv, 2.0 * du * dv);
            fourth[0] += re2 * re2 - im2 * im2;
            fourth[1] += 2.0 * re2 * im2;
        }
        Some(Self { n, centre: [cu, cv], uu, vv, uv, fourth })
    }

    /// The larger and smaller second moment about the principal axes.
    fn principal(&self) -> [f64; 2] {
        let mean = (self.uu + self.vv) / 2.0;
        let spread = (((self.uu - self.vv) / 2.0).powi(2) + self.uv * self.uv).sqrt();
        [mean + spread, mean - spread]
    }

    /// Whether the axes are `LONG_SIDE_RATIO` or more apart (a rectangle).
    fn has_long_side(&self) -> bool {
        let [major, minor] = self.principal();
        minor > 0.0 && major / minor >= LONG_SIDE_RATIO
    }

    /// The major axis' angle (deg, modulo 180; as `quarter_turn` reads it).
    fn major_deg(&self) -> f32 {
        (0.5 * (2.0 * self.uv).atan2(self.uu - self.vv).to_degrees()) as f32
    }

    /// For a cloth with a long side (`None` without one): `quarter_turn`'s
    /// turn (deg: -90, 0 or 90) and the long side's angle after it, in the
    /// network's window. The angle is where the demonstrator reads a
    /// rectangle at that rotation (any rectangle's window), against the
    /// network's window (a square's).
    fn quarter(&self) -> Option<(f32, f32)> {
        if !self.has_long_side() {
            return None;
        }
        let canonical_deg = CanonicalPose::of(&ClothShape::Rect { nx: 2, ny: 1 }, self.major_deg()).canonical_deg;
        let [lo, hi] = window_deg(&ClothShape::Square { n: 2 });
        let turn = if canonical_deg >= hi {
            -90.0
        } else if canonical_deg < lo {
            90.0
        } else {
            0.0
        };
        Some((turn, canonical_deg + turn))
    }

    /// A square's rotation (deg, modulo 90): the phase of its fourth
    /// moment, whose peaks are its corners, 45 deg from its sides.
    fn square_deg(&self) -> f32 {
        let phase = self.fourth[1].atan2(self.fourth[0]) - std::f64::consts::PI;
        (phase / 4.0).to_degrees() as f32
    }

    /// The long side in particles of the flat cloth with these moments as
    /// the reference camera at `width_px` sees it: the filled rectangle's
    /// long side (px; a side a's second moment is a^2 / 12 per pixel) over
    /// one particle spacing's pixels, plus one.
    fn side_particles(&self, width_px: usize) -> f64 {
        (12.0 * self.principal()[0] / self.n).sqrt() / particle_px(width_px) + 1.0
    }
}

/// The rotations (deg) that `--views canonical` brings a cloth into: the
/// paper's configurations', the range its models are measured on.
pub const PAPER_ROTATIONS_DEG: [f32; 2] = [0.0, 60.0];

/// The sides (particles, a rectangle's long one) that `--views canonical`
/// zooms a cloth into: the paper's configurations' and training's, 50 to
/// 59, half a particle either way (a mask measures to about that).
pub const PAPER_SIDES: [f64; 2] = [49.5, 59.5];

/// Turns smaller than this (deg) are not made: a flat mask's rotation
/// measures to about half of it, and the paper's 0 and 60 stay unturned.
pub const TURN_TOLERANCE_DEG: f32 = 1.5;

/// A cloth's side in particles as `mask` (`width_px` square) shows it to
/// the reference camera at that width, flat on the table: its long side
/// (px, second moments) over one particle spacing's pixels, plus one
/// (tested to half a particle on every configuration set's cloths).
/// `None` for an empty mask.
pub fn measured_side(mask: &[bool], width_px: usize) -> Option<f64> {
    MaskMoments::of(mask, width_px).map(|m| m.side_particles(width_px))
}

/// One particle spacing of a cloth flat on the table (its particles at
/// their rest height), in the reference camera's pixels at `width_px`.
fn particle_px(width_px: usize) -> f64 {
    let camera = Camera { width_px: width_px as u32, ..Camera::default() };
    let distance_m = camera.height_m - SimConfig::default().rest_height_m;
    (DEFAULT_SPACING_M * camera.focal_px() / distance_m) as f64
}

/// The side (particles) that `--views canonical` zooms a cloth of `side`
/// to: itself inside `PAPER_SIDES`, their middle (54.5) outside. The middle
/// was chosen over the nearer end on `pose-validation` (mean fraction 0.996,
/// docs/HISTORY.md "canonical-middle"); at the small end All Corners
/// Inward's picks land inside the corners (docs/HISTORY.md "aci-small").
fn canonical_side(side: f64) -> f64 {
    let [small, large] = PAPER_SIDES;
    if (small..=large).contains(&side) { side } else { (small + large) / 2.0 }
}

/// `--views canonical`'s motion for a flat cloth seen as `mask` (`width_px`
/// square, the reference camera's): a turn and a zoom about the cloth's
/// centroid that bring it into the paper's rotations and sizes, keeping the
/// pose-canonical demonstrator's labels; the identity where it lies there
/// already (on the paper's configurations, so Table I does not move).
///
/// * Rotation: a rectangle's long side (as `quarter_turn`, whose quarter
///   turn this includes) or a square's corners (the fourth moment, modulo
///   90) give its angle in the network's window [-22.5, 67.5); outside
///   `PAPER_ROTATIONS_DEG` it is turned to the nearer end, by at least
///   `TURN_TOLERANCE_DEG`. Inside one symmetry's window the demonstrator's
///   labels turn with the cloth, so the turned picture's action, turned
///   back, is its action.
/// * Size: the long side (`measured_side`) outside `PAPER_SIDES` is zoomed
///   to their middle (`canonical_side`).
pub fn canonical_motion(mask: &[bool], width_px: usize) -> Motion {
    let Some(m) = MaskMoments::of(mask, width_px) else {
        return Motion::IDENTITY;
    };
    let (quarter, angle) = m
        .quarter()
        .unwrap_or_else(|| (0.0, CanonicalPose::of(&ClothShape::Square { n: 2 }, m.square_deg()).canonical_deg));
    let [lo, hi] = PAPER_ROTATIONS_DEG;
    let fine = angle.clamp(lo, hi) - angle;
    let fine = if fine.abs() < TURN_TOLERANCE_DEG { 0.0 } else { fine };
    let side = m.side_particles(width_px);
    let scale = ((canonical_side(side) - 1.0) / (side - 1.0)) as f32;
    let deg = quarter + fine;
    if deg == 0.0 && scale == 1.0 {
        return Motion::IDENTITY;
    }
    let pivot = m.centre.map(|c| c as f32);
    Motion::about(pivot, deg, scale, width_px)
}

impl Reading {
    /// Whether this is the paper's reading (one view, the place anywhere).
    pub fn is_paper(self) -> bool {
        self == Reading::default()
    }

    /// What a run's header line gets: nothing for the paper's reading.
    pub fn described(self) -> String {
        format!("{}{}", self.place.described(), self.views.described())
    }

    /// What a policy's name gets after its checkpoint: nothing for the paper's reading.
    pub fn suffix(self) -> String {
        format!("{}{}", self.place.suffix(), self.views.suffix())
    }
}

/// Parses `text` as one of `all`'s names; the error lists them.
fn parse_named<T: Copy>(text: &str, all: &[(T, &'static str)], what: &str) -> Result<T, String> {
    all.iter().find(|(_, n)| *n == text).map(|(v, _)| *v).ok_or_else(|| {
        format!("{what} {text:?}: give one of {}", all.iter().map(|(_, n)| *n).collect::<Vec<_>>().join(", "))
    })
}

fn name_of<T: PartialEq>(v: &T, all: &[(T, &'static str)]) -> &'static str {
    all.iter().find(|(x, _)| x == v).map_or("?", |(_, n)| n)
}

impl FromStr for Place {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_named(s, &Place::ALL, "place")
    }
}

impl FromStr for Views {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_named(s, &Views::ALL, "views")
    }
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(name_of(self, &Place::ALL))
    }
}

impl fmt::Display for Views {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(name_of(self, &Views::ALL))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_ones_list_the_good() {
        for (p, n) in Place::ALL {
            assert_eq!((n.parse::<Place>(), p.to_string()), (Ok(p), n.to_string()));
        }
        for (v, n) in Views::ALL {
            assert_eq!((n.parse::<Views>(), v.to_string()), (Ok(v), n.to_string()));
        }
        let err = "sideways".parse::<Views>().unwrap_err();
        assert!(err.contains("one, tta, wide, patch, quarter, canonical"), "{err}");
        assert!(Reading::default().is_paper() && Reading::default().suffix().is_empty());
        let r = Reading { place: Place::OnCloth, views: Views::Wide };
        assert_eq!(r.suffix(), "+place-on-cloth+views-wide");
    }

    /// A filled rectangle `a` x `b` px turned by `deg`, centred in a `w` px image.
    fn rect_mask(w: usize, a: f64, b: f64, deg: f64) -> Vec<bool> {
        let (s, c) = deg.to_radians().sin_cos();
        let m = (w as f64 - 1.0) / 2.0;
        (0..w * w)
            .map(|i| {
                let (x, y) = ((i % w) as f64 - m, (i / w) as f64 - m);
                let (along, across) = (c * x + s * y, -s * x + c * y);
                along.abs() <= a / 2.0 && across.abs() <= b / 2.0
            })
            .collect()
    }

    #[test]
    fn a_long_side_outside_the_window_is_turned_back_a_quarter() {
        let turn = |a, b, deg| quarter_turn(&rect_mask(224, a, b, deg), 224).deg;
        // The paper's rectangles (0 to 60 deg) and the window's inside: not turned.
        for deg in [-15.0, 0.0, 30.0, 45.0, 60.0, 180.0, 225.0] {
            assert_eq!(turn(120.0, 105.0, deg), 0.0, "{deg} deg");
        }
        // Upright: turned back a quarter; past the demonstrator's window
        // edge (112.5 deg, its labels half a turn on) turned on a quarter.
        for deg in [75.0, 90.0, 105.0, -90.0, 270.0] {
            assert_eq!(turn(120.0, 105.0, deg), -90.0, "{deg} deg");
        }
        for deg in [120.0, 135.0, 150.0, -30.0, 330.0] {
            assert_eq!(turn(120.0, 105.0, deg), 90.0, "{deg} deg");
        }
        // A square has no long side; an empty mask no cloth.
        for deg in [0.0, 30.0, 90.0, 110.0] {
            assert_eq!(turn(110.0, 110.0, deg), 0.0, "square at {deg} deg");
        }
        assert_eq!(quarter_turn(&vec![false; 64 * 64], 64), Motion::IDENTITY);
        // Turned, the rectangle's long side is back in the window.
        let mask = rect_mask(224, 120.0, 105.0, 110.0);
        let turned: Vec<f32> = turn_mask(&mask, 224);
        let back: Vec<bool> = turned.iter().map(|v| *v > 0.5).collect();
        assert_eq!(quarter_turn(&back, 224), Motion::IDENTITY);
        assert_eq!(back.iter().filter(|b| **b).count(), mask.iter().filter(|b| **b).count());
    }

    #[test]
    fn canonical_motion_turns_and_zooms_into_the_papers_poses() {
        let px = particle_px(224);
        let square = |n: f64, deg| rect_mask(224, (n - 1.0) * px, (n - 1.0) * px, deg);
        let motion = |mask: Vec<bool>| canonical_motion(&mask, 224);
        // Inside the paper's rotations and sizes: not moved.
        for deg in [0.0, 30.0, 45.0, 60.0, 90.0, 120.0] {
            assert_eq!(motion(square(55.0, deg)), Motion::IDENTITY, "{deg} deg");
        }
        // Outside 0 to 60 (in the square's window [-22.5, 67.5)): to the nearer end.
        for (deg, turn) in [(75.0, 15.0), (65.0, -5.0), (-10.0, 10.0), (160.0, 20.0)] {
            let m = motion(square(55.0, deg));
            assert!((m.deg - turn).abs() < 1.0 && m.scale == 1.0, "{deg} deg: {m:?}, not {turn}");
        }
        // Outside 50 to 59 particles: zoomed to their middle, about the centroid.
        for (n, zoom) in [(44.0, 53.5 / 43.0), (64.0, 53.5 / 63.0)] {
            let m = motion(square(n, 30.0));
            assert!(m.deg == 0.0 && (m.scale - zoom as f32).abs() < 0.01, "{n}: {m:?}, not {zoom}");
            let c = m.apply([111.5, 111.5], 224);
            assert!((c[0] - 111.5).abs() < 0.1 && (c[1] - 111.5).abs() < 0.1, "{c:?}");
        }
        // A rectangle standing upright: its quarter turn.
        let upright = rect_mask(224, 56.0 * px, 48.0 * px, 90.0);
        assert!((canonical_motion(&upright, 224).deg + 90.0).abs() < 1.0);
        assert_eq!(canonical_motion(&vec![false; 64 * 64], 64), Motion::IDENTITY);
        let measured = measured_side(&square(52.0, 20.0), 224).unwrap();
        assert!((measured - 52.0).abs() < 0.3, "{measured}");
    }

    fn turn_mask(mask: &[bool], w: usize) -> Vec<f32> {
        let frame: Vec<f32> = mask.iter().map(|b| f32::from(u8::from(*b))).collect();
        quarter_turn(mask, w).warp(&frame, w)
    }
}
