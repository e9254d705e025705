//! How a network's heatmaps are read (`--place`, `--views`): the paper's
//! reading is the default; the others are ours. Stored in every report of a
//! network (`Report::reading`) so that a reading is a field, not a suffix of
//! the policy's name to parse back.

use std::fmt;
use std::str::FromStr;

use foldsformer_policy::{FoldsformerConfig, Motion, patch_views, tta_views, wide_views};
use foldsformer_sim::ClothShape;
use foldsformer_sim::pose::{CanonicalPose, window_deg};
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
    pub const ALL: [(Views, &'static str); 5] = [
        (Views::One, "one"),
        (Views::Tta, "tta"),
        (Views::Wide, "wide"),
        (Views::Patch, "patch"),
        (Views::Quarter, "quarter"),
    ];

    /// The motions of the observation these views are, for the network of
    /// `cfg` (`Quarter`'s turn is chosen per episode: the identity here).
    pub fn motions(self, cfg: &FoldsformerConfig) -> Vec<Motion> {
        match self {
            Views::One | Views::Quarter => vec![Motion::IDENTITY],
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
    let (mut n, mut su, mut sv) = (0f64, 0f64, 0f64);
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        n += 1.0;
        su += (i % width_px) as f64;
        sv += (i / width_px) as f64;
    }
    if n < 3.0 {
        return Motion::IDENTITY;
    }
    let (cu, cv) = (su / n, sv / n);
    let (mut uu, mut vv, mut uv) = (0f64, 0f64, 0f64);
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (du, dv) = ((i % width_px) as f64 - cu, (i / width_px) as f64 - cv);
        uu += du * du;
        vv += dv * dv;
        uv += du * dv;
    }
    let mean = (uu + vv) / 2.0;
    let spread = (((uu - vv) / 2.0).powi(2) + uv * uv).sqrt();
    if mean - spread <= 0.0 || (mean + spread) / (mean - spread) < LONG_SIDE_RATIO {
        return Motion::IDENTITY;
    }
    let major_deg = (0.5 * (2.0 * uv).atan2(uu - vv).to_degrees()) as f32;
    // Where the demonstrator reads a rectangle at that rotation (any
    // rectangle's window), against the network's (a square's).
    let canonical_deg = CanonicalPose::of(&ClothShape::Rect { nx: 2, ny: 1 }, major_deg).canonical_deg;
    let [lo, hi] = window_deg(&ClothShape::Square { n: 2 });
    let deg = if canonical_deg >= hi {
        -90.0
    } else if canonical_deg < lo {
        90.0
    } else {
        return Motion::IDENTITY;
    };
    Motion { deg, shift: [0.0, 0.0] }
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
        assert!(err.contains("one, tta, wide, patch, quarter"), "{err}");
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

    fn turn_mask(mask: &[bool], w: usize) -> Vec<f32> {
        let frame: Vec<f32> = mask.iter().map(|b| f32::from(u8::from(*b))).collect();
        quarter_turn(mask, w).warp(&frame, w)
    }
}
