//! How a network's heatmaps are read (`--place`, `--views`): the paper's
//! reading is the default; the others are ours. Stored in every report of a
//! network (`Report::reading`) so that a reading is a field, not a suffix of
//! the policy's name to parse back.

use std::fmt;
use std::str::FromStr;

use foldsformer_policy::{FoldsformerConfig, Motion, patch_views, tta_views, wide_views};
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
    pub const ALL: [(Views, &'static str); 4] =
        [(Views::One, "one"), (Views::Tta, "tta"), (Views::Wide, "wide"), (Views::Patch, "patch")];

    /// The motions of the observation these views are, for the network of `cfg`.
    pub fn motions(self, cfg: &FoldsformerConfig) -> Vec<Motion> {
        match self {
            Views::One => vec![Motion::IDENTITY],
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
        }
    }

    /// What a policy's name gets: nothing for the paper's one view.
    pub fn suffix(self) -> &'static str {
        match self {
            Views::One => "",
            Views::Tta => "+views-tta",
            Views::Wide => "+views-wide",
            Views::Patch => "+views-patch",
        }
    }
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
        assert!(err.contains("one, tta, wide, patch"), "{err}");
        assert!(Reading::default().is_paper() && Reading::default().suffix().is_empty());
        let r = Reading { place: Place::OnCloth, views: Views::Wide };
        assert_eq!(r.suffix(), "+place-on-cloth+views-wide");
    }
}
