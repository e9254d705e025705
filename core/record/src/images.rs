//! Images on disk: 16-bit depth PNGs (0.1 mm units), RGB and mask PNGs.

use std::path::Path;

use foldsformer_sim::Frame;
use image::{ImageBuffer, Luma};

use crate::error::RecordError;

/// Depth PNGs store depth in units of 0.1 mm: value = round(depth_m * 10000).
pub const DEPTH_PNG_UNITS_PER_M: f32 = 10_000.0;

/// Writes a depth image (m) as a 16-bit PNG in 0.1 mm units.
pub fn write_depth_png(path: &Path, depth_m: &[f32], width_px: u32) -> Result<(), RecordError> {
    let png = encode_depth_png(depth_m, width_px).map_err(|why| RecordError::invalid(path, why))?;
    std::fs::write(path, png).map_err(RecordError::io(path))
}

/// Encodes a depth image (m) as the bytes of a 16-bit PNG in 0.1 mm units.
pub fn encode_depth_png(depth_m: &[f32], width_px: u32) -> Result<Vec<u8>, String> {
    let units: Vec<u16> =
        depth_m.iter().map(|d| (d * DEPTH_PNG_UNITS_PER_M).round().clamp(0.0, 65535.0) as u16).collect();
    let img = ImageBuffer::<Luma<u16>, _>::from_raw(width_px, width_px, units)
        .ok_or_else(|| "depth image size does not match its width".to_string())?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| format!("cannot encode: {e}"))?;
    Ok(png)
}

/// Reads a 16-bit depth PNG back to metres; it must be `width_px` square.
pub fn read_depth_png(path: &Path, width_px: u32) -> Result<Vec<f32>, RecordError> {
    let img = image::open(path).map_err(|e| RecordError::invalid(path, format!("not a readable PNG: {e}")))?;
    if img.color() != image::ColorType::L16 {
        return Err(RecordError::invalid(
            path,
            format!("a depth frame must be 16-bit grey, this one is {:?}", img.color()),
        ));
    }
    let img = img.to_luma16();
    if img.dimensions() != (width_px, width_px) {
        return Err(RecordError::invalid(path, format!("is {:?}, expected {width_px} x {width_px}", img.dimensions())));
    }
    Ok(img.as_raw().iter().map(|&u| u as f32 / DEPTH_PNG_UNITS_PER_M).collect())
}

/// Writes depth.png, rgb.png and mask.png of a frame into `dir`.
pub fn write_frame_pngs(dir: &Path, frame: &Frame) -> Result<(), RecordError> {
    let w = frame.width_px;
    write_depth_png(&dir.join("depth.png"), &frame.depth_m, w)?;
    let rgb =
        image::RgbImage::from_raw(w, w, frame.rgb.clone()).ok_or_else(|| RecordError::invalid(dir, "rgb size"))?;
    let path = dir.join("rgb.png");
    rgb.save(&path).map_err(|e| RecordError::invalid(&path, format!("cannot write: {e}")))?;
    let mask = image::GrayImage::from_raw(w, w, frame.mask.iter().map(|&m| if m { 255 } else { 0 }).collect())
        .ok_or_else(|| RecordError::invalid(dir, "mask size"))?;
    let path = dir.join("mask.png");
    mask.save(&path).map_err(|e| RecordError::invalid(&path, format!("cannot write: {e}")))
}
