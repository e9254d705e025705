//! `Camera`: the top-down pinhole of SPEC section 2.
//!
//! Pixel coordinates are continuous: pixel index (column u, row v) has its
//! centre at (u, v), so the image spans [-0.5, W - 0.5) and the principal
//! point W/2 is the centre of pixel W/2 (as in SoftGym's back-projection).
//! Columns grow with world x, rows with world y:
//! `u = cx + fx * x / depth`, `v = cy + fy * y / depth`, `depth = height - z`.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{SimError, finite};

/// A pinhole camera looking straight down at the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Image width and height (px). Default 224.
    pub width_px: u32,
    /// Height of the optical centre above the table (m). Default 0.65.
    pub height_m: f32,
    /// Field of view, horizontal and vertical (deg). Default 45.
    pub fov_deg: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self { width_px: 224, height_m: 0.65, fov_deg: 45.0 }
    }
}

impl Camera {
    /// The reference camera at `width_px` x `width_px`.
    pub fn new(width_px: u32) -> Result<Self, SimError> {
        if width_px < 8 || width_px > 4096 {
            return Err(SimError::InvalidConfig {
                field: "width_px",
                value: width_px as f64,
                why: "the image must be 8 to 4096 pixels wide",
            });
        }
        Ok(Self { width_px, ..Self::default() })
    }

    /// Focal length (px): `W / (2 tan(fov / 2))`; 270.39 at 224 px.
    pub fn focal_px(&self) -> f32 {
        self.width_px as f32 / (2.0 * (self.fov_deg.to_radians() / 2.0).tan())
    }

    /// Principal point (px), both axes: `W / 2`.
    pub fn center_px(&self) -> f32 {
        self.width_px as f32 / 2.0
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        (self.width_px * self.width_px) as usize
    }

    /// The intrinsic matrix K (pixels from camera-frame metres).
    pub fn pixel_from_camera(&self) -> Matrix3<f32> {
        let (f, c) = (self.focal_px(), self.center_px());
        Matrix3::new(f, 0.0, c, 0.0, f, c, 0.0, 0.0, 1.0)
    }

    /// Depth along the optical axis of a point at height `z_m` (m).
    pub fn depth_of(&self, z_m: f32) -> f32 {
        self.height_m - z_m
    }

    /// Continuous pixel coordinates (u, v) of a world point.
    pub fn pixel_from_world(&self, p: Vector3<f32>) -> Vector2<f32> {
        let q = self.pixel_from_camera() * Vector3::new(p.x, p.y, self.depth_of(p.z));
        Vector2::new(q.x / q.z, q.y / q.z)
    }

    /// The world point seen at continuous pixel `uv` at `depth_m` along the axis.
    pub fn world_from_pixel(&self, uv: Vector2<f32>, depth_m: f32) -> Vector3<f32> {
        let (f, c) = (self.focal_px(), self.center_px());
        Vector3::new((uv.x - c) * depth_m / f, (uv.y - c) * depth_m / f, self.height_m - depth_m)
    }

    /// The pixel index that contains continuous coordinates `uv`, if inside the image.
    pub fn pixel_index(&self, uv: Vector2<f32>) -> Option<(u32, u32)> {
        let (u, v) = ((uv.x + 0.5).floor(), (uv.y + 0.5).floor());
        let w = self.width_px as f32;
        (u >= 0.0 && v >= 0.0 && u < w && v < w).then_some((u as u32, v as u32))
    }

    /// Whether every point projects at least `margin_px` inside the image's edge.
    pub fn sees_all(&self, points: &[Vector3<f32>], margin_px: f32) -> bool {
        let (lo, hi) = (margin_px - 0.5, self.width_px as f32 - 0.5 - margin_px);
        points.iter().all(|p| {
            let uv = self.pixel_from_world(*p);
            uv.x >= lo && uv.y >= lo && uv.x <= hi && uv.y <= hi
        })
    }

    /// Back-projects pixel `uv` through a depth image of this camera: the
    /// point on whatever the pixel sees (cloth or table).
    pub fn world_from_pixel_depth(&self, uv: Vector2<f32>, depth_m: &[f32]) -> Result<Vector3<f32>, SimError> {
        finite("pixel u", uv.x as f64)?;
        finite("pixel v", uv.y as f64)?;
        if depth_m.len() != self.pixels() {
            return Err(SimError::ImageSize { what: "depth image", got: depth_m.len(), expected: self.pixels() });
        }
        let (u, v) = self.pixel_index(uv).ok_or_else(|| SimError::Parse {
            what: "a pixel",
            input: format!("{},{}", uv.x, uv.y),
            why: format!("it lies outside the {0} x {0} image; use 0..{1}", self.width_px, self.width_px - 1),
        })?;
        let d = depth_m[(v * self.width_px + u) as usize];
        Ok(self.world_from_pixel(uv, d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_intrinsics() {
        let c = Camera::default();
        assert!((c.focal_px() - 270.39).abs() < 0.01);
        assert_eq!(c.center_px(), 112.0);
        let half_view = c.height_m * 112.0 / c.focal_px();
        assert!((2.0 * half_view - 0.5385).abs() < 0.001);
    }
}
