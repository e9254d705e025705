//! Keypoints: SPEC section 5's grid keypoints and our garment keypoints.
//!
//! ```text
//!  0  5  2      0,1,2,3: corners (0,0) (0,ny-1) (nx-1,0) (nx-1,ny-1)
//!  4  8  7      4,5,6,7: edge midpoints (0,my) (mx,0) (mx,ny-1) (nx-1,my)
//!  1  6  3      8: centre of the bounding box of all particles, on the table
//! ```
//! with `mx = (nx - 1) / 2`, `my = (ny - 1) / 2` (integer division), laid
//! out before rotation. Positions are read from the current state.

use nalgebra::Vector3;

use crate::cloth::{Cloth, GridDims};

/// Number of grid keypoints, the centre included.
pub const GRID_KEYPOINTS: usize = 9;

/// The particles of grid keypoints 0..=7 (8, the centre, is not a particle).
pub fn grid_keypoint_particles(dims: GridDims) -> [usize; 8] {
    grid_keypoint_particles_by(dims, |x, y| dims.index(x, y))
}

/// The particles of grid keypoints 0..=7 under a labelling: `label(x, y)`
/// is the particle that it calls grid cell (x, y) (see `crate::pose`).
pub fn grid_keypoint_particles_by(dims: GridDims, label: impl Fn(usize, usize) -> usize) -> [usize; 8] {
    let GridDims { nx, ny } = dims;
    let (mx, my) = ((nx - 1) / 2, (ny - 1) / 2);
    [
        label(0, 0),
        label(0, ny - 1),
        label(nx - 1, 0),
        label(nx - 1, ny - 1),
        label(0, my),
        label(mx, 0),
        label(mx, ny - 1),
        label(nx - 1, my),
    ]
}

/// The centre of the particles' bounding box, projected onto the table (z = 0).
pub fn bbox_center(cloth: &Cloth) -> Vector3<f32> {
    let mut lo = cloth.positions[0];
    let mut hi = cloth.positions[0];
    for p in &cloth.positions {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let c = (lo + hi) / 2.0;
    Vector3::new(c.x, c.y, 0.0)
}

/// The nine grid keypoints' current positions (m), or `None` for a garment.
pub fn grid_keypoints(cloth: &Cloth) -> Option<[Vector3<f32>; GRID_KEYPOINTS]> {
    Some(grid_keypoints_at(cloth, &grid_keypoint_particles(cloth.grid()?)))
}

/// The current positions (m) of keypoint particles 0..=7, and the centre.
pub fn grid_keypoints_at(cloth: &Cloth, particles: &[usize; 8]) -> [Vector3<f32>; GRID_KEYPOINTS] {
    let mut out = [Vector3::zeros(); GRID_KEYPOINTS];
    for (o, &p) in out.iter_mut().zip(particles) {
        *o = cloth.positions[p];
    }
    out[8] = bbox_center(cloth);
    out
}

/// A garment keypoint: its name and the particle nearest its outline point.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedKeypoint {
    /// For example `left_sleeve_end`.
    pub name: String,
    /// The keypoint particle.
    pub particle: usize,
}

/// The garment's keypoints (see `Garment::named_points`); empty for grids.
pub fn garment_keypoints(cloth: &Cloth) -> Vec<NamedKeypoint> {
    cloth
        .named_points()
        .iter()
        .map(|(name, p)| {
            let particle = cloth
                .rest_xy()
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - p).norm_squared().total_cmp(&(b.1 - p).norm_squared()))
                .map(|(k, _)| k)
                .unwrap_or(0);
            NamedKeypoint { name: name.clone(), particle }
        })
        .collect()
}
