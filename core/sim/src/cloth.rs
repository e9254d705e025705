//! `Cloth`: the particles, their triangle mesh and their constraints, and
//! `ClothSpec`, the description a cloth is built from.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Rotation2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{SimError, finite, positive};
use crate::garment::Garment;
use crate::topology::{self, DistanceConstraint};

/// The default particle spacing of SoftGym's cloth (m).
pub const DEFAULT_SPACING_M: f32 = 0.00625;
/// The largest grid side accepted (particles); 120 x 6.25 mm = 0.75 m.
pub const MAX_GRID_SIDE: usize = 120;

/// The shape of a cloth, before it is laid on the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum ClothShape {
    /// A square grid of `n` x `n` particles.
    Square {
        /// Particles per side.
        n: usize,
    },
    /// A rectangular grid of `nx` (along x) by `ny` (along y) particles.
    Rect {
        /// Particles along x.
        nx: usize,
        /// Particles along y.
        ny: usize,
    },
    /// A garment built from one of our outlines (see `garment.rs`).
    Garment {
        /// Which garment.
        garment: Garment,
    },
}

impl ClothShape {
    /// The grid dimensions, for grid cloths.
    pub fn grid(&self) -> Option<(usize, usize)> {
        match *self {
            ClothShape::Square { n } => Some((n, n)),
            ClothShape::Rect { nx, ny } => Some((nx, ny)),
            ClothShape::Garment { .. } => None,
        }
    }
}

impl ClothShape {
    /// A grid's longer side (particles); `None` for a garment, which has one size.
    pub fn long_side(&self) -> Option<usize> {
        match *self {
            ClothShape::Square { n } => Some(n),
            ClothShape::Rect { nx, ny } => Some(nx.max(ny)),
            ClothShape::Garment { .. } => None,
        }
    }
}

impl fmt::Display for ClothShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClothShape::Square { n } => write!(f, "square:{n}"),
            ClothShape::Rect { nx, ny } => write!(f, "rect:{nx}x{ny}"),
            ClothShape::Garment { garment } => write!(f, "{garment}"),
        }
    }
}

impl FromStr for ClothShape {
    type Err = SimError;

    /// Reads `square:N`, `rect:NXxNY`, `tshirt` or `shorts`.
    fn from_str(s: &str) -> Result<Self, SimError> {
        let err = |why: &str| SimError::Parse {
            what: "a cloth",
            input: s.to_string(),
            why: format!("{why}; use square:N, rect:NXxNY (particles per side), tshirt or shorts"),
        };
        let count = |t: &str| -> Result<usize, SimError> {
            t.trim().parse::<usize>().map_err(|_| err(&format!("{t:?} is not a whole number of particles")))
        };
        let shape = match s.trim().split_once(':') {
            Some(("square", n)) => {
                let n = count(n)?;
                ClothShape::Square { n }
            }
            Some(("rect", dims)) => {
                let (a, b) = dims.split_once('x').ok_or_else(|| err("a rectangle needs two sides, as rect:55x44"))?;
                ClothShape::Rect { nx: count(a)?, ny: count(b)? }
            }
            Some((kind, _)) => return Err(err(&format!("unknown cloth kind {kind:?}"))),
            None => match s.trim() {
                "tshirt" => ClothShape::Garment { garment: Garment::TShirt },
                "shorts" => ClothShape::Garment { garment: Garment::Shorts },
                _ => return Err(err("unknown cloth")),
            },
        };
        shape.check()?;
        Ok(shape)
    }
}

impl ClothShape {
    fn check(&self) -> Result<(), SimError> {
        if let Some((nx, ny)) = self.grid() {
            if nx < 2 || ny < 2 {
                return Err(SimError::GridTooSmall { nx, ny });
            }
            if nx > MAX_GRID_SIDE || ny > MAX_GRID_SIDE {
                return Err(SimError::GridTooLarge { nx, ny, max: MAX_GRID_SIDE });
            }
        }
        Ok(())
    }
}

/// Everything needed to build a cloth lying flat on the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClothSpec {
    /// The shape.
    pub shape: ClothShape,
    /// Distance between neighbouring particles (m). Default 0.00625.
    pub spacing_m: f32,
    /// Rotation about the vertical axis, from +x toward +y (deg). Default 0.
    pub rotate_deg: f32,
    /// Where the centre of the cloth's bounding box lies on the table (m). Default (0, 0).
    pub center_xy_m: [f32; 2],
}

impl ClothSpec {
    /// A cloth of this shape at the default spacing, centred, not rotated.
    pub fn new(shape: ClothShape) -> Self {
        Self { shape, spacing_m: DEFAULT_SPACING_M, rotate_deg: 0.0, center_xy_m: [0.0, 0.0] }
    }

    /// The same, rotated by `deg` about the vertical.
    pub fn rotated(mut self, deg: f32) -> Self {
        self.rotate_deg = deg;
        self
    }

    /// A square grid cloth of `n` x `n` particles.
    pub fn square(n: usize) -> Self {
        Self::new(ClothShape::Square { n })
    }

    /// A rectangular grid cloth of `nx` x `ny` particles.
    pub fn rect(nx: usize, ny: usize) -> Self {
        Self::new(ClothShape::Rect { nx, ny })
    }
}

/// Grid dimensions of a grid cloth: particle (x, y) has index `y * nx + x`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct GridDims {
    /// Particles along x.
    pub nx: usize,
    /// Particles along y.
    pub ny: usize,
}

impl GridDims {
    /// The particle index of grid cell (x, y).
    pub fn index(&self, x: usize, y: usize) -> usize {
        y * self.nx + x
    }

    /// The grid cell (x, y) of a particle index.
    pub fn cell(&self, index: usize) -> (usize, usize) {
        (index % self.nx, index / self.nx)
    }
}

/// A cloth: particles with positions and velocities, a triangle mesh over
/// them and the distance constraints that hold it together.
///
/// Invariant: `positions`, `velocities`, `inv_mass` and `rest_xy` all have
/// one entry per particle; triangles and constraints index into them.
#[derive(Debug, Clone)]
pub struct Cloth {
    spec: ClothSpec,
    grid: Option<GridDims>,
    /// Current positions (m), world frame: z up, table at z = 0.
    pub positions: Vec<Vector3<f32>>,
    /// Current velocities (m/s).
    pub velocities: Vec<Vector3<f32>>,
    pub(crate) inv_mass: Vec<f32>,
    pub(crate) rest_xy: Vec<Vector2<f32>>,
    triangles: Vec<[u32; 3]>,
    constraints: Vec<DistanceConstraint>,
    named_points: Vec<(String, Vector2<f32>)>,
}

impl Cloth {
    /// Builds the cloth of `spec` lying flat at `rest_height_m` with total mass `mass_kg`.
    pub fn new(spec: &ClothSpec, rest_height_m: f32, mass_kg: f32) -> Result<Self, SimError> {
        positive("particle spacing (m)", spec.spacing_m as f64)?;
        finite("rotation (deg)", spec.rotate_deg as f64)?;
        finite("cloth centre x (m)", spec.center_xy_m[0] as f64)?;
        finite("cloth centre y (m)", spec.center_xy_m[1] as f64)?;
        positive("rest height (m)", rest_height_m as f64)?;
        positive("cloth mass (kg)", mass_kg as f64)?;
        spec.shape.check()?;
        let s = spec.spacing_m;
        let (grid, rest_xy, triangles, constraints, named_points) = match spec.shape {
            ClothShape::Square { n } => grid_parts(n, n, s),
            ClothShape::Rect { nx, ny } => grid_parts(nx, ny, s),
            ClothShape::Garment { garment } => {
                let outline = garment.outline();
                let mesh = outline.sample(s)?;
                let constraints = topology::mesh_constraints(&mesh.rest_xy, &mesh.triangles);
                let named = garment.named_points().into_iter().map(|(name, p)| (name.to_string(), p)).collect();
                (None, mesh.rest_xy, mesh.triangles, constraints, named)
            }
        };
        let n = rest_xy.len();
        let rotation = Rotation2::new(spec.rotate_deg.to_radians());
        let center = Vector2::new(spec.center_xy_m[0], spec.center_xy_m[1]);
        let positions = rest_xy
            .iter()
            .map(|p| {
                let q = rotation * p + center;
                Vector3::new(q.x, q.y, rest_height_m)
            })
            .collect();
        Ok(Self {
            spec: spec.clone(),
            grid,
            positions,
            velocities: vec![Vector3::zeros(); n],
            inv_mass: vec![n as f32 / mass_kg; n],
            rest_xy,
            triangles,
            constraints,
            named_points,
        })
    }

    /// The description this cloth was built from.
    pub fn spec(&self) -> &ClothSpec {
        &self.spec
    }

    /// Grid dimensions, for grid cloths.
    pub fn grid(&self) -> Option<GridDims> {
        self.grid
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the cloth has no particles (never true for a built cloth).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Inverse masses (1/kg), equal for all particles.
    pub fn inv_mass(&self) -> &[f32] {
        &self.inv_mass
    }

    /// Rest positions in the cloth's own flat frame, centred, unrotated (m).
    pub fn rest_xy(&self) -> &[Vector2<f32>] {
        &self.rest_xy
    }

    /// The triangle mesh, counter-clockwise seen from above in the rest frame.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The distance constraints (stretch, shear, bend).
    pub fn constraints(&self) -> &[DistanceConstraint] {
        &self.constraints
    }

    /// Named outline points of a garment, in the rest frame (m); empty for grids.
    pub fn named_points(&self) -> &[(String, Vector2<f32>)] {
        &self.named_points
    }

    /// Maps a point of the rest frame to where it lay on the table initially (m).
    pub fn rest_to_table(&self, p: Vector2<f32>) -> Vector2<f32> {
        let rotation = Rotation2::new(self.spec.rotate_deg.to_radians());
        rotation * p + Vector2::new(self.spec.center_xy_m[0], self.spec.center_xy_m[1])
    }

    /// Every particle on the table at its initial pose, at rest.
    pub fn reset(&mut self, rest_height_m: f32) {
        let rotation = Rotation2::new(self.spec.rotate_deg.to_radians());
        let center = Vector2::new(self.spec.center_xy_m[0], self.spec.center_xy_m[1]);
        for (p, r) in self.positions.iter_mut().zip(&self.rest_xy) {
            let q = rotation * r + center;
            *p = Vector3::new(q.x, q.y, rest_height_m);
        }
        self.velocities.iter_mut().for_each(|v| *v = Vector3::zeros());
    }

    /// Replaces the particle state, for example with one read from an archive.
    pub fn set_state(&mut self, positions: &[Vector3<f32>]) -> Result<(), SimError> {
        if positions.len() != self.len() {
            return Err(SimError::ParticleCount { a: positions.len(), b: self.len() });
        }
        self.positions.copy_from_slice(positions);
        self.velocities.iter_mut().for_each(|v| *v = Vector3::zeros());
        Ok(())
    }
}

type Parts = (Option<GridDims>, Vec<Vector2<f32>>, Vec<[u32; 3]>, Vec<DistanceConstraint>, Vec<(String, Vector2<f32>)>);

fn grid_parts(nx: usize, ny: usize, s: f32) -> Parts {
    let dims = GridDims { nx, ny };
    let x0 = (nx - 1) as f32 * s / 2.0;
    let y0 = (ny - 1) as f32 * s / 2.0;
    let mut rest = Vec::with_capacity(nx * ny);
    for y in 0..ny {
        for x in 0..nx {
            rest.push(Vector2::new(x as f32 * s - x0, y as f32 * s - y0));
        }
    }
    let mut triangles = Vec::with_capacity(2 * (nx - 1) * (ny - 1));
    for y in 0..ny - 1 {
        for x in 0..nx - 1 {
            let a = dims.index(x, y) as u32;
            let b = dims.index(x + 1, y) as u32;
            let c = dims.index(x, y + 1) as u32;
            let d = dims.index(x + 1, y + 1) as u32;
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    let constraints = topology::grid_constraints(dims, s);
    (Some(dims), rest, triangles, constraints, Vec::new())
}
