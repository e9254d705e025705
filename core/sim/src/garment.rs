//! Garments: 2-D outlines we designed for a T-shirt and shorts, and their
//! sampling into a particle mesh at the cloth's spacing.
//!
//! The paper folds a 50 x 35 cm T-shirt and 40 x 32 cm shorts in the real
//! world only; no mesh was published. Ours are those garments scaled by 0.8
//! so that they fit the camera's 0.54 m view at any rotation:
//!
//! * **T-shirt**, 40 cm sleeve end to sleeve end, 28 cm collar to hem; body
//!   24 cm wide; sleeves 5 cm wide, angled down; a 10 cm collar dipping 2 cm.
//! * **Shorts**, 28 cm at the waist, 32 cm across the leg hems, 25.6 cm tall;
//!   the legs part 10.8 cm above the hem, 4 cm apart at the hem.
//!
//! In the cloth's own frame x points right and y points down the garment
//! (collar or waist at negative y), as it appears in the camera image at 0 deg.

use std::fmt;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::{SimError, positive};

/// The garments we ship outlines for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Garment {
    /// A T-shirt, 40 x 28 cm.
    #[serde(rename = "tshirt", alias = "t-shirt")]
    TShirt,
    /// Shorts, 32 x 25.6 cm.
    Shorts,
}

impl fmt::Display for Garment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Garment::TShirt => "tshirt",
            Garment::Shorts => "shorts",
        })
    }
}

const CM: f32 = 0.01;

/// T-shirt outline (cm), clockwise on screen, starting at the collar's left end.
const TSHIRT_CM: [(f32, f32); 15] = [
    (-5.0, -14.0),
    (-2.5, -12.5),
    (0.0, -12.0),
    (2.5, -12.5),
    (5.0, -14.0),
    (11.0, -12.5),
    (20.0, -5.0),
    (17.0, -1.0),
    (12.0, -5.0),
    (12.0, 14.0),
    (-12.0, 14.0),
    (-12.0, -5.0),
    (-17.0, -1.0),
    (-20.0, -5.0),
    (-11.0, -12.5),
];

/// Shorts outline (cm), clockwise on screen, starting at the waist's left end.
const SHORTS_CM: [(f32, f32); 7] =
    [(-14.0, -12.8), (14.0, -12.8), (16.0, 12.8), (2.0, 12.8), (0.0, 2.0), (-2.0, 12.8), (-16.0, 12.8)];

impl Garment {
    /// The garment's outline, in metres, in the cloth's own frame.
    pub fn outline(&self) -> Outline {
        let cm = match self {
            Garment::TShirt => &TSHIRT_CM[..],
            Garment::Shorts => &SHORTS_CM[..],
        };
        Outline { points: cm.iter().map(|&(x, y)| Vector2::new(x * CM, y * CM)).collect() }
    }

    /// The garment's keypoints: names and where they lie in the cloth's own
    /// frame (m). The particle nearest each is the keypoint particle.
    ///
    /// T-shirt: `left_sleeve_end`, `right_sleeve_end` (middle of each sleeve's
    /// opening), `left_shoulder`, `right_shoulder`, `left_hem`, `right_hem`
    /// (the hem's corners), `collar` (the middle of the collar).
    /// Shorts: `waist_left`, `waist_right`, `left_leg_outer`,
    /// `left_leg_inner`, `right_leg_inner`, `right_leg_outer` (hem corners),
    /// `crotch`.
    pub fn named_points(&self) -> Vec<(&'static str, Vector2<f32>)> {
        let p = |x: f32, y: f32| Vector2::new(x * CM, y * CM);
        match self {
            Garment::TShirt => vec![
                ("left_sleeve_end", p(-18.5, -3.0)),
                ("right_sleeve_end", p(18.5, -3.0)),
                ("left_shoulder", p(-11.0, -12.5)),
                ("right_shoulder", p(11.0, -12.5)),
                ("left_hem", p(-12.0, 14.0)),
                ("right_hem", p(12.0, 14.0)),
                ("collar", p(0.0, -12.0)),
            ],
            Garment::Shorts => vec![
                ("waist_left", p(-14.0, -12.8)),
                ("waist_right", p(14.0, -12.8)),
                ("left_leg_outer", p(-16.0, 12.8)),
                ("left_leg_inner", p(-2.0, 12.8)),
                ("right_leg_inner", p(2.0, 12.8)),
                ("right_leg_outer", p(16.0, 12.8)),
                ("crotch", p(0.0, 2.0)),
            ],
        }
    }
}

/// A simple polygon (m): at least 3 finite points, no two edges crossing,
/// non-zero area.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    points: Vec<Vector2<f32>>,
}

/// A sampled outline: particles in the cloth's own frame and triangles over them.
#[derive(Debug, Clone, PartialEq)]
pub struct OutlineMesh {
    /// Particle positions (m), flat.
    pub rest_xy: Vec<Vector2<f32>>,
    /// Triangles, counter-clockwise in (x, y).
    pub triangles: Vec<[u32; 3]>,
}

impl Outline {
    /// Checks the points and makes an outline of them.
    pub fn new(points: Vec<Vector2<f32>>) -> Result<Self, SimError> {
        let bad = |why: String| SimError::InvalidOutline { why };
        if points.len() < 3 {
            return Err(bad(format!("{} points given; an outline needs at least 3", points.len())));
        }
        for (k, p) in points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(bad(format!("point {k} is ({}, {}): points must be finite", p.x, p.y)));
            }
        }
        let outline = Self { points };
        if let Some((a, b)) = outline.first_crossing() {
            return Err(bad(format!("edges {a} and {b} cross: the outline must not intersect itself")));
        }
        if outline.area_m2().abs() < 1e-8 {
            return Err(bad("the outline encloses no area".to_string()));
        }
        Ok(outline)
    }

    /// The points (m).
    pub fn points(&self) -> &[Vector2<f32>] {
        &self.points
    }

    /// Signed area (m^2), positive when counter-clockwise in (x, y).
    pub fn area_m2(&self) -> f32 {
        let n = self.points.len();
        (0..n)
            .map(|k| {
                let (a, b) = (self.points[k], self.points[(k + 1) % n]);
                a.x * b.y - b.x * a.y
            })
            .sum::<f32>()
            / 2.0
    }

    /// Even-odd point-in-polygon test.
    pub fn contains(&self, p: Vector2<f32>) -> bool {
        let n = self.points.len();
        let mut inside = false;
        for k in 0..n {
            let (a, b) = (self.points[k], self.points[(k + n - 1) % n]);
            if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
                inside = !inside;
            }
        }
        inside
    }

    fn first_crossing(&self) -> Option<(usize, usize)> {
        let n = self.points.len();
        let seg = |k: usize| (self.points[k], self.points[(k + 1) % n]);
        for a in 0..n {
            for b in a + 1..n {
                let adjacent = b == a + 1 || (a == 0 && b == n - 1);
                let (p1, p2) = seg(a);
                let (q1, q2) = seg(b);
                if adjacent {
                    // Adjacent edges may only share their common point: reject folding back.
                    let (u, v) = if b == a + 1 { (p1 - p2, q2 - q1) } else { (p2 - p1, q1 - q2) };
                    let cross = u.x * v.y - u.y * v.x;
                    if cross.abs() < 1e-12 && u.dot(&v) > 0.0 {
                        return Some((a, b));
                    }
                } else if segments_cross(p1, p2, q1, q2) {
                    return Some((a, b));
                }
            }
        }
        None
    }

    /// Samples particles on a square lattice of `spacing_m` inside the
    /// outline and triangulates the lattice cells that lie inside: cells with
    /// 4 corners inside give 2 triangles (diagonals alternating in a
    /// checkerboard, so the cloth has no preferred shear), cells with 3 give 1.
    pub fn sample(&self, spacing_m: f32) -> Result<OutlineMesh, SimError> {
        let s = positive("particle spacing (m)", spacing_m as f64)? as f32;
        let (mut lo, mut hi) = (self.points[0], self.points[0]);
        for p in &self.points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let center = (lo + hi) / 2.0;
        let kx = ((hi.x - lo.x) / (2.0 * s)).ceil() as i64;
        let ky = ((hi.y - lo.y) / (2.0 * s)).ceil() as i64;
        if kx > 200 || ky > 200 {
            return Err(SimError::InvalidOutline {
                why: format!("the outline spans {} x {} m, too large for spacing {s} m", hi.x - lo.x, hi.y - lo.y),
            });
        }
        let (w, h) = ((2 * kx + 1) as usize, (2 * ky + 1) as usize);
        let at = |x: usize, y: usize| center + Vector2::new((x as i64 - kx) as f32 * s, (y as i64 - ky) as f32 * s);
        let inside: Vec<bool> = (0..w * h).map(|k| self.contains(at(k % w, k / w))).collect();
        let mut triangles_lattice = Vec::new();
        for y in 0..h - 1 {
            for x in 0..w - 1 {
                let (a, b, c, d) = (y * w + x, y * w + x + 1, (y + 1) * w + x, (y + 1) * w + x + 1);
                let tris: [[usize; 3]; 2] =
                    if (x + y) % 2 == 0 { [[a, b, d], [a, d, c]] } else { [[a, b, c], [b, d, c]] };
                let all = [a, b, c, d].iter().all(|&k| inside[k]);
                for t in tris {
                    let corners_in = t.iter().all(|&k| inside[k]);
                    let centroid = (at(t[0] % w, t[0] / w) + at(t[1] % w, t[1] / w) + at(t[2] % w, t[2] / w)) / 3.0;
                    if corners_in && (all || self.contains(centroid)) {
                        triangles_lattice.push(t);
                    }
                }
                if !all {
                    // Three corners inside: the triangle over them, if the split above missed it.
                    let corners = [a, b, d, c];
                    let ins: Vec<usize> = corners.iter().copied().filter(|&k| inside[k]).collect();
                    if ins.len() == 3 {
                        let t = [ins[0], ins[1], ins[2]];
                        let centroid = (at(t[0] % w, t[0] / w) + at(t[1] % w, t[1] / w) + at(t[2] % w, t[2] / w)) / 3.0;
                        let already = triangles_lattice.iter().any(|u: &[usize; 3]| {
                            let mut u = *u;
                            let mut v = t;
                            u.sort_unstable();
                            v.sort_unstable();
                            u == v
                        });
                        if !already && self.contains(centroid) {
                            triangles_lattice.push(t);
                        }
                    }
                }
            }
        }
        // Keep only lattice points used by a triangle, numbered row by row.
        let mut index = vec![u32::MAX; w * h];
        for t in &triangles_lattice {
            for &k in t {
                index[k] = 0;
            }
        }
        let mut rest_xy = Vec::new();
        for k in 0..w * h {
            if index[k] == 0 {
                index[k] = rest_xy.len() as u32;
                rest_xy.push(at(k % w, k / w) - center);
            }
        }
        if triangles_lattice.is_empty() {
            return Err(SimError::InvalidOutline {
                why: format!("no particle fits inside the outline at spacing {s} m: make it larger"),
            });
        }
        let triangles: Vec<[u32; 3]> = triangles_lattice
            .iter()
            .map(|t| {
                let mut t = [index[t[0]], index[t[1]], index[t[2]]];
                let (p, q, r) = (rest_xy[t[0] as usize], rest_xy[t[1] as usize], rest_xy[t[2] as usize]);
                let cross = (q - p).x * (r - p).y - (q - p).y * (r - p).x;
                if cross < 0.0 {
                    t.swap(1, 2);
                }
                t
            })
            .collect();
        let mut rest_xy = rest_xy;
        self.snap_boundary(&mut rest_xy, &triangles, s, center);
        Ok(OutlineMesh { rest_xy, triangles })
    }

    /// Moves each particle on the mesh's boundary onto the nearest point of
    /// the outline when that lies within 1.05 spacings, unless this would
    /// flatten one of its triangles to under a fifth of its area: the
    /// lattice's staircase becomes the outline's straight edges.
    fn snap_boundary(&self, rest_xy: &mut [Vector2<f32>], triangles: &[[u32; 3]], s: f32, center: Vector2<f32>) {
        let mut edges: std::collections::BTreeMap<(u32, u32), u32> = std::collections::BTreeMap::new();
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let mut on_boundary = vec![false; rest_xy.len()];
        for (&(a, b), &count) in &edges {
            if count == 1 {
                on_boundary[a as usize] = true;
                on_boundary[b as usize] = true;
            }
        }
        let mut tris_of: Vec<Vec<usize>> = vec![Vec::new(); rest_xy.len()];
        for (k, t) in triangles.iter().enumerate() {
            for &v in t {
                tris_of[v as usize].push(k);
            }
        }
        let area = |p: &[Vector2<f32>], t: &[u32; 3]| {
            let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
            ((b - a).x * (c - a).y - (b - a).y * (c - a).x) / 2.0
        };
        let n = self.points.len();
        for v in 0..rest_xy.len() {
            if !on_boundary[v] {
                continue;
            }
            // The outline is in its own frame; the mesh is centred on its bounding box.
            let p = rest_xy[v] + center;
            let mut best = (f32::INFINITY, p);
            for k in 0..n {
                let (a, b) = (self.points[k], self.points[(k + 1) % n]);
                let ab = b - a;
                let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
                let q = a + ab * t;
                let d = (q - p).norm();
                if d < best.0 {
                    best = (d, q);
                }
            }
            if best.0 >= 1.05 * s {
                continue;
            }
            let old = rest_xy[v];
            let before: Vec<f32> = tris_of[v].iter().map(|&k| area(rest_xy, &triangles[k])).collect();
            rest_xy[v] = best.1 - center;
            let flattened = tris_of[v].iter().zip(&before).any(|(&k, &a0)| area(rest_xy, &triangles[k]) < 0.2 * a0);
            if flattened {
                rest_xy[v] = old;
            }
        }
    }
}

fn segments_cross(p1: Vector2<f32>, p2: Vector2<f32>, q1: Vector2<f32>, q2: Vector2<f32>) -> bool {
    let orient = |a: Vector2<f32>, b: Vector2<f32>, c: Vector2<f32>| {
        let v = (b - a).x * (c - a).y - (b - a).y * (c - a).x;
        if v > 1e-12 {
            1
        } else if v < -1e-12 {
            -1
        } else {
            0
        }
    };
    let on_segment = |a: Vector2<f32>, b: Vector2<f32>, c: Vector2<f32>| {
        c.x >= a.x.min(b.x) && c.x <= a.x.max(b.x) && c.y >= a.y.min(b.y) && c.y <= a.y.max(b.y)
    };
    let (o1, o2, o3, o4) = (orient(p1, p2, q1), orient(p1, p2, q2), orient(q1, q2, p1), orient(q1, q2, p2));
    if o1 != o2 && o3 != o4 && o1 * o2 <= 0 && o3 * o4 <= 0 && (o1 != 0 || o2 != 0) {
        return true;
    }
    (o1 == 0 && on_segment(p1, p2, q1))
        || (o2 == 0 && on_segment(p1, p2, q2))
        || (o3 == 0 && on_segment(q1, q2, p1))
        || (o4 == 0 && on_segment(q1, q2, p2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_outlines_are_valid_and_sized_as_documented() {
        for g in [Garment::TShirt, Garment::Shorts] {
            let outline = Outline::new(g.outline().points().to_vec()).expect("valid outline");
            let mesh = outline.sample(0.00625).expect("samples");
            let (mut lo, mut hi) = (mesh.rest_xy[0], mesh.rest_xy[0]);
            for p in &mesh.rest_xy {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
            let size = hi - lo;
            let (w, h) = match g {
                Garment::TShirt => (0.40, 0.28),
                Garment::Shorts => (0.32, 0.256),
            };
            assert!((size.x - w).abs() < 0.015, "{g} width {}", size.x);
            assert!((size.y - h).abs() < 0.015, "{g} height {}", size.y);
            let area: f32 = mesh
                .triangles
                .iter()
                .map(|t| {
                    let (p, q, r) =
                        (mesh.rest_xy[t[0] as usize], mesh.rest_xy[t[1] as usize], mesh.rest_xy[t[2] as usize]);
                    ((q - p).x * (r - p).y - (q - p).y * (r - p).x) / 2.0
                })
                .sum();
            let analytic = outline.area_m2().abs();
            assert!(area > 0.0, "triangles are counter-clockwise");
            assert!((area - analytic).abs() / analytic < 0.08, "{g}: mesh {area} vs outline {analytic}");
        }
    }

    #[test]
    fn bad_outlines_are_refused() {
        let p = |x: f32, y: f32| Vector2::new(x, y);
        assert!(Outline::new(vec![]).is_err());
        assert!(Outline::new(vec![p(0.0, 0.0), p(1.0, 0.0)]).is_err());
        assert!(Outline::new(vec![p(0.0, 0.0), p(1.0, 0.0), p(2.0, 0.0)]).is_err(), "no area");
        assert!(Outline::new(vec![p(0.0, 0.0), p(f32::NAN, 0.0), p(0.0, 1.0)]).is_err());
        let bowtie = vec![p(0.0, 0.0), p(0.1, 0.1), p(0.1, 0.0), p(0.0, 0.1)];
        let err = Outline::new(bowtie).expect_err("self-intersecting");
        assert!(err.to_string().contains("cross"), "{err}");
        let square = Outline::new(vec![p(0.0, 0.0), p(0.1, 0.0), p(0.1, 0.1), p(0.0, 0.1)]).expect("square");
        assert!(square.sample(0.0).is_err());
        assert!(square.sample(f32::NAN).is_err());
        assert!(square.sample(1.0).is_err(), "nothing fits");
    }
}
