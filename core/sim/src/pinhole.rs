//! `Pinhole`: any pinhole depth camera (a RealSense over a table), posed
//! anywhere, and a z-buffer rasteriser of the cloth and the table through it.
//!
//! The simulator's own `Camera` looks straight down from a fixed height;
//! this one is what a real capture comes from. Frames are OpenCV's: x to
//! the image's right, y down the image, z along the optical axis, so pixel
//! `(u, v) = (cx + fx x / z, cy + fy y / z)` with the same continuous pixel
//! convention as `Camera` (pixel index (u, v) has its centre at (u, v)).
//! Depth is z-depth along the optical axis (m), as depth cameras report it.

use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::cloth::Cloth;
use crate::error::SimError;

/// A pinhole camera's intrinsics: image size and the projection (px).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point, column (px).
    pub cx: f64,
    /// Principal point, row (px).
    pub cy: f64,
}

impl Intrinsics {
    /// A RealSense D435-like depth stream at 640 x 480: fx = fy = 615 px,
    /// the principal point at the image's centre.
    pub fn realsense_640x480() -> Self {
        Self { width_px: 640, height_px: 480, fx: 615.0, fy: 615.0, cx: 319.5, cy: 239.5 }
    }

    /// Checks the values: a size of 8 to 8192 px, finite positive focal
    /// lengths and a principal point inside the image.
    pub fn check(&self) -> Result<(), SimError> {
        for (what, v) in [("width", self.width_px), ("height", self.height_px)] {
            if !(8..=8192).contains(&v) {
                return Err(SimError::Parse {
                    what: "intrinsics",
                    input: format!("{what} {v} px"),
                    why: "the image must be 8 to 8192 pixels on each side".into(),
                });
            }
        }
        for (what, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(SimError::Parse {
                    what: "intrinsics",
                    input: format!("{what} = {v}"),
                    why: "focal lengths are positive numbers of pixels (fx about 615 for a RealSense at 640 x 480)"
                        .into(),
                });
            }
        }
        let inside = |c: f64, n: u32| c.is_finite() && c >= -0.5 && c <= n as f64 - 0.5;
        if !inside(self.cx, self.width_px) || !inside(self.cy, self.height_px) {
            return Err(SimError::Parse {
                what: "intrinsics",
                input: format!("cx = {}, cy = {}", self.cx, self.cy),
                why: format!(
                    "the principal point must lie inside the {} x {} image (in pixels, not normalised)",
                    self.width_px, self.height_px
                ),
            });
        }
        Ok(())
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width_px as usize * self.height_px as usize
    }

    /// Continuous pixel of a camera-frame point (m); `None` behind the camera.
    pub fn pixel_from_camera(&self, p: Vector3<f64>) -> Option<Vector2<f64>> {
        (p.z > 1e-9).then(|| Vector2::new(self.cx + self.fx * p.x / p.z, self.cy + self.fy * p.y / p.z))
    }

    /// The camera-frame point seen at continuous pixel `uv` at z-depth `depth_m`.
    pub fn camera_from_pixel(&self, uv: Vector2<f64>, depth_m: f64) -> Vector3<f64> {
        Vector3::new((uv.x - self.cx) * depth_m / self.fx, (uv.y - self.cy) * depth_m / self.fy, depth_m)
    }
}

/// A posed pinhole camera over the simulator's table (world z up, the table at z = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// The intrinsics.
    pub intrinsics: Intrinsics,
    /// The camera's pose: world points from camera-frame points.
    pub world_from_camera: Isometry3<f64>,
}

/// A rendered depth capture.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    /// z-depth (m), row-major, `width_px` x `height_px`; 0 where there is no reading.
    pub depth_m: Vec<f32>,
    /// Whether a pixel sees cloth.
    pub mask: Vec<bool>,
}

impl Pinhole {
    /// A camera at `eye` (world, m) looking at `target`, its image's x axis
    /// lying over the table's x axis (not turned about the vertical).
    pub fn looking_at(intrinsics: Intrinsics, eye: Point3<f64>, target: Point3<f64>) -> Result<Self, SimError> {
        intrinsics.check()?;
        let z = target - eye;
        if z.norm() < 1e-6 {
            return Err(SimError::Parse {
                what: "camera pose",
                input: format!("eye {eye}, target {target}"),
                why: "the camera must look somewhere: give a target away from the eye".into(),
            });
        }
        let z = z.normalize();
        // x over the table's x axis: x = X + a Z with a such that x is
        // orthogonal to the optical axis (the camera is not turned about the vertical).
        if z.z.abs() < 1e-3 {
            return Err(SimError::Parse {
                what: "camera pose",
                input: format!("eye {eye}, target {target}"),
                why: "the camera looks along the table; tilt it down towards the table".into(),
            });
        }
        let x = Vector3::new(1.0, 0.0, -z.x / z.z).normalize();
        let y = z.cross(&x);
        let rot = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
        let world_from_camera =
            Isometry3::from_parts(eye.coords.into(), nalgebra::UnitQuaternion::from_rotation_matrix(&rot));
        Ok(Self { intrinsics, world_from_camera })
    }

    /// Renders the cloth and the table (the plane z = 0 of the world; a
    /// pixel whose ray misses the table reads 0, no reading).
    pub fn render(&self, cloth: &Cloth) -> DepthFrame {
        let k = self.intrinsics;
        let (w, h) = (k.width_px as usize, k.height_px as usize);
        let camera_from_world = self.world_from_camera.inverse();
        // Table: the ray of each pixel meets z = 0.
        let eye = self.world_from_camera.translation.vector;
        let rot = self.world_from_camera.rotation;
        let mut depth = vec![0.0f32; w * h];
        for v in 0..h {
            for u in 0..w {
                let ray_cam = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
                let ray = rot * ray_cam;
                if ray.z < -1e-9 {
                    // Point eye + t ray with z = 0; the ray's camera z is 1, so t is the z-depth.
                    let t = -eye.z / ray.z;
                    if t > 0.0 {
                        depth[v * w + u] = t as f32;
                    }
                }
            }
        }
        // Cloth: triangles, depth interpolated as 1/z (exact for a pinhole).
        let projected: Vec<Option<[f64; 3]>> = cloth
            .positions
            .iter()
            .map(|p| {
                let q = camera_from_world * Point3::new(p.x as f64, p.y as f64, p.z as f64);
                k.pixel_from_camera(q.coords).map(|uv| [uv.x, uv.y, 1.0 / q.z])
            })
            .collect();
        let mut inv_z = vec![0.0f64; w * h];
        let mut mask = vec![false; w * h];
        for t in cloth.triangles() {
            let (Some(pa), Some(pb), Some(pc)) =
                (projected[t[0] as usize], projected[t[1] as usize], projected[t[2] as usize])
            else {
                continue;
            };
            let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
            if area.abs() < 1e-12 {
                continue;
            }
            let umin = pa[0].min(pb[0]).min(pc[0]).ceil().max(0.0);
            let umax = pa[0].max(pb[0]).max(pc[0]).floor().min(w as f64 - 1.0);
            let vmin = pa[1].min(pb[1]).min(pc[1]).ceil().max(0.0);
            let vmax = pa[1].max(pb[1]).max(pc[1]).floor().min(h as f64 - 1.0);
            if umin > umax || vmin > vmax {
                continue;
            }
            let inv_area = 1.0 / area;
            let mut v = vmin;
            while v <= vmax {
                let mut u = umin;
                while u <= umax {
                    let l0 = ((pb[0] - u) * (pc[1] - v) - (pb[1] - v) * (pc[0] - u)) * inv_area;
                    let l1 = ((pc[0] - u) * (pa[1] - v) - (pc[1] - v) * (pa[0] - u)) * inv_area;
                    let l2 = 1.0 - l0 - l1;
                    if l0 >= 0.0 && l1 >= 0.0 && l2 >= 0.0 {
                        let iz = l0 * pa[2] + l1 * pb[2] + l2 * pc[2];
                        let i = v as usize * w + u as usize;
                        if iz > inv_z[i] {
                            inv_z[i] = iz;
                            mask[i] = true;
                        }
                    }
                    u += 1.0;
                }
                v += 1.0;
            }
        }
        for i in 0..w * h {
            if mask[i] {
                depth[i] = (1.0 / inv_z[i]) as f32;
            }
        }
        DepthFrame { depth_m: depth, mask }
    }
}
