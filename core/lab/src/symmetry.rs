//! The symmetric variants of an expert's final state (SPEC section 10's
//! "minimum over symmetric variants", reported separately and labelled).
//!
//! A square cloth looks the same under the 8 symmetries of the square, a
//! rectangle under 4, our garments under a left-right mirror. Folding a
//! mirrored version of the task (corner 1 onto 2 instead of 2 onto 1) ends
//! in the mirror image of the expert's final state, with particles
//! relabelled. We compute that image from the expert's final state instead
//! of simulating every variant: each particle's final position is mapped
//! through the symmetry about the cloth's centre, in the cloth's own frame,
//! and given to the particle the symmetry sends it to. (For a solver that
//! were exactly symmetric both ways agree; ours visits constraints in a
//! fixed order, so a re-simulated variant differs by the solver's own
//! asymmetry, well under a millimetre on flat folds.)

use foldsformer_sim::Cloth;
use nalgebra::{Matrix2, Rotation2, Vector2, Vector3};

/// One symmetry of a cloth's rest shape.
#[derive(Debug, Clone, PartialEq)]
pub struct ClothSymmetry {
    /// The linear map of the plane, in the cloth's own frame.
    pub map: Matrix2<f32>,
    /// `perm[i]` is the particle that particle `i` maps to.
    pub perm: Vec<usize>,
}

/// The symmetries of the cloth's rest shape that pair its particles one to
/// one, identity first.
pub fn cloth_symmetries(cloth: &Cloth) -> Vec<ClothSymmetry> {
    let mirror_x = Matrix2::new(-1.0, 0.0, 0.0, 1.0);
    let mirror_y = Matrix2::new(1.0, 0.0, 0.0, -1.0);
    let transpose = Matrix2::new(0.0, 1.0, 1.0, 0.0);
    let id = Matrix2::identity();
    let maps: Vec<Matrix2<f32>> = match cloth.grid() {
        Some(dims) => {
            let mut group = vec![id, mirror_x, mirror_y, mirror_x * mirror_y];
            if dims.nx == dims.ny {
                let more: Vec<_> = group.iter().map(|m| transpose * m).collect();
                group.extend(more);
            }
            group
        }
        None => vec![id, mirror_x],
    };
    // A garment's lattice need not be exactly symmetric: a map whose nearest
    // particles do not pair up one to one is left out.
    maps.into_iter()
        .map(|map| ClothSymmetry { perm: permutation(cloth, &map), map })
        .filter(|s| {
            let mut seen = vec![false; s.perm.len()];
            s.perm.iter().all(|&j| !std::mem::replace(&mut seen[j], true))
        })
        .collect()
}

/// The particle nearest to each particle's mapped rest position: exact for
/// grids (computed from the grid index), nearest-neighbour for garments.
fn permutation(cloth: &Cloth, map: &Matrix2<f32>) -> Vec<usize> {
    let rest = cloth.rest_xy();
    if let Some(dims) = cloth.grid() {
        let s = cloth.spec().spacing_m;
        let (cx, cy) = ((dims.nx - 1) as f32 / 2.0, (dims.ny - 1) as f32 / 2.0);
        return rest
            .iter()
            .map(|p| {
                let q = map * p;
                let x = (q.x / s + cx).round().clamp(0.0, (dims.nx - 1) as f32) as usize;
                let y = (q.y / s + cy).round().clamp(0.0, (dims.ny - 1) as f32) as usize;
                dims.index(x, y)
            })
            .collect();
    }
    rest.iter()
        .map(|p| {
            let q = map * p;
            rest.iter()
                .enumerate()
                .min_by(|a, b| (a.1 - q).norm_squared().total_cmp(&(b.1 - q).norm_squared()))
                .map_or(0, |(k, _)| k)
        })
        .collect()
}

/// The final state of the symmetric variant: particle `perm[i]` ends where
/// the symmetry takes particle `i`'s final position.
pub fn mapped_state(cloth: &Cloth, symmetry: &ClothSymmetry, positions: &[Vector3<f32>]) -> Vec<Vector3<f32>> {
    let spec = cloth.spec();
    let rot = Rotation2::new(spec.rotate_deg.to_radians());
    let world_map = rot.matrix() * symmetry.map * rot.matrix().transpose();
    let c = Vector2::new(spec.center_xy_m[0], spec.center_xy_m[1]);
    let mut out = positions.to_vec();
    for (i, p) in positions.iter().enumerate() {
        let q = c + world_map * (p.xy() - c);
        out[symmetry.perm[i]] = Vector3::new(q.x, q.y, p.z);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use foldsformer_sim::ClothSpec;

    #[test]
    fn symmetries_map_a_flat_cloth_onto_itself() {
        for spec in [
            ClothSpec::square(9).rotated(30.0),
            ClothSpec::rect(9, 6).rotated(-20.0),
            ClothSpec::new("tshirt".parse().unwrap()),
        ] {
            let cloth = Cloth::new(&spec, 0.005, 0.0054).unwrap();
            let syms = cloth_symmetries(&cloth);
            // A garment's mirror counts only where its lattice pairs up one to one.
            let expected = match (cloth.grid(), spec.shape.grid()) {
                (None, _) => 1..=2,
                (Some(_), Some((9, 9))) => 8..=8,
                _ => 4..=4,
            };
            assert!(expected.contains(&syms.len()), "{:?}: {} symmetries", spec.shape, syms.len());
            for sym in &syms {
                let mut seen = sym.perm.clone();
                seen.sort_unstable();
                seen.dedup();
                assert_eq!(seen.len(), cloth.len(), "a symmetry is a permutation");
                let mapped = mapped_state(&cloth, sym, &cloth.positions);
                let worst = mapped.iter().zip(&cloth.positions).map(|(a, b)| (a - b).norm()).fold(0.0f32, f32::max);
                // Grids map exactly; a garment's lattice, up to a spacing.
                let tolerance = if cloth.grid().is_some() { 1e-5 } else { 0.00625 };
                assert!(worst < tolerance, "{:?}: flat cloth maps onto itself within {worst} m", spec.shape);
            }
        }
    }
}
