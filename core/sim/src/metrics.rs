//! Metrics of SPEC section 10: mean particle distance, mask IoU, wrinkle ratio.

use image::GrayImage;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::render::Frame;

/// Mean Euclidean distance between the same particles of two states (mm),
/// over all particles, with no alignment.
pub fn mean_particle_distance_mm(a: &[Vector3<f32>], b: &[Vector3<f32>]) -> Result<f64, SimError> {
    if a.len() != b.len() || a.is_empty() {
        return Err(SimError::ParticleCount { a: a.len(), b: b.len() });
    }
    let sum: f64 = a.iter().zip(b).map(|(p, q)| (p - q).norm() as f64).sum();
    Ok(1000.0 * sum / a.len() as f64)
}

/// Intersection over union of two masks of the same size; two empty masks give 1.
pub fn iou(a: &[bool], b: &[bool]) -> Result<f64, SimError> {
    if a.len() != b.len() {
        return Err(SimError::ImageSize { what: "second mask", got: b.len(), expected: a.len() });
    }
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        inter += (x && y) as usize;
        union += (x || y) as usize;
    }
    Ok(if union == 0 { 1.0 } else { inter as f64 / union as f64 })
}

/// Thresholds of the Canny detector behind the wrinkle ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WrinkleConfig {
    /// Canny's low hysteresis threshold on the grey gradient magnitude. Default 12.
    pub low_threshold: f32,
    /// Canny's high hysteresis threshold. Default 30.
    pub high_threshold: f32,
}

impl Default for WrinkleConfig {
    fn default() -> Self {
        Self { low_threshold: 12.0, high_threshold: 30.0 }
    }
}

/// Fraction of cloth pixels that Canny (Gaussian sigma 1.4, then the
/// thresholds of `cfg`) marks as edges on the frame's grey shading image.
/// The grey image is the cloth's Lambert shade with the background filled
/// with the mean cloth shade, so a flat cloth scores near 0 and folds,
/// layer edges and wrinkles raise it. 0 for an empty mask.
pub fn wrinkle_ratio(frame: &Frame, cfg: &WrinkleConfig) -> f64 {
    let w = frame.width_px;
    let Some(grey) = GrayImage::from_raw(w, w, frame.grey.clone()) else {
        return 0.0;
    };
    let edges = imageproc::edges::canny(&grey, cfg.low_threshold, cfg.high_threshold);
    let (mut on, mut area) = (0usize, 0usize);
    for (k, px) in edges.as_raw().iter().enumerate() {
        if frame.mask.get(k).copied().unwrap_or(false) {
            area += 1;
            on += (*px > 0) as usize;
        }
    }
    if area == 0 { 0.0 } else { on as f64 / area as f64 }
}
