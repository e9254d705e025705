//! Distance constraints: SoftGym's grid topology and the generic one for
//! triangle meshes.

use std::collections::BTreeMap;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::cloth::GridDims;

/// What a distance constraint models; each kind has its own compliance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ConstraintKind {
    /// Between mesh neighbours (grid: the 4 axis neighbours).
    Stretch,
    /// Grid diagonals.
    Shear,
    /// Two steps apart (grid) or across a mesh edge.
    Bend,
}

/// Keeps particles `i` and `j` at `rest_m` apart.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DistanceConstraint {
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Rest length (m).
    pub rest_m: f32,
    /// What it models.
    pub kind: ConstraintKind,
}

/// SoftGym's grid springs: stretch to the 4 neighbours, shear on both
/// diagonals, bend to the particle two steps away along each axis.
/// Ordered row by row so that the solver walks memory forward.
pub fn grid_constraints(dims: GridDims, spacing_m: f32) -> Vec<DistanceConstraint> {
    let GridDims { nx, ny } = dims;
    let diagonal = spacing_m * std::f32::consts::SQRT_2;
    let mut out = Vec::with_capacity(6 * nx * ny);
    let mut push = |a: usize, b: usize, rest_m: f32, kind| {
        out.push(DistanceConstraint { i: a as u32, j: b as u32, rest_m, kind });
    };
    for y in 0..ny {
        for x in 0..nx {
            let p = dims.index(x, y);
            if x + 1 < nx {
                push(p, dims.index(x + 1, y), spacing_m, ConstraintKind::Stretch);
            }
            if y + 1 < ny {
                push(p, dims.index(x, y + 1), spacing_m, ConstraintKind::Stretch);
            }
            if x + 1 < nx && y + 1 < ny {
                push(p, dims.index(x + 1, y + 1), diagonal, ConstraintKind::Shear);
                push(dims.index(x + 1, y), dims.index(x, y + 1), diagonal, ConstraintKind::Shear);
            }
            if x + 2 < nx {
                push(p, dims.index(x + 2, y), 2.0 * spacing_m, ConstraintKind::Bend);
            }
            if y + 2 < ny {
                push(p, dims.index(x, y + 2), 2.0 * spacing_m, ConstraintKind::Bend);
            }
        }
    }
    out
}

/// Mesh springs: stretch along every triangle edge, bend across every
/// interior edge (between the two vertices opposite it).
pub fn mesh_constraints(rest_xy: &[Vector2<f32>], triangles: &[[u32; 3]]) -> Vec<DistanceConstraint> {
    // Edge -> opposite vertices, in a BTreeMap so that the order is deterministic.
    let mut edges: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(c);
        }
    }
    let dist = |a: u32, b: u32| (rest_xy[a as usize] - rest_xy[b as usize]).norm();
    let mut out = Vec::with_capacity(edges.len() * 2);
    for (&(a, b), opposite) in &edges {
        out.push(DistanceConstraint { i: a, j: b, rest_m: dist(a, b), kind: ConstraintKind::Stretch });
        if let [c, d] = opposite[..] {
            out.push(DistanceConstraint { i: c, j: d, rest_m: dist(c, d), kind: ConstraintKind::Bend });
        }
    }
    out
}
