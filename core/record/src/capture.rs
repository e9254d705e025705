//! A real camera's files: depth captures (16-bit PNG or NumPy .npy), cloth
//! masks, and the calibration file of `foldsformer act --calibration`.
//!
//! - Depth PNG: one 16-bit grey channel, `depth_scale_m` metres a unit
//!   (0.001, millimetres, as a RealSense writes them); 0 is no reading.
//! - Depth .npy: a 2-D array (rows, columns), float32 in metres (0 or NaN:
//!   no reading) or uint16 in `depth_scale_m` units.
//! - Mask: a PNG of any kind (a pixel is cloth where any channel is
//!   non-zero), or a 2-D .npy of bool, uint8, uint16 or float32 (non-zero).
//! - Calibration (JSON): the intrinsics `width`, `height`, `fx`, `fy`, `cx`,
//!   `cy` (px); optionally `depth_scale_m`, the table's plane in the camera
//!   frame (`table_plane`: `normal`, `height_m`) and `base_from_camera`, a
//!   4 x 4 row-major transform to a robot's base frame (m).

use std::path::Path;

use foldsformer_lab::TablePlane;
use foldsformer_sim::Intrinsics;
use serde::{Deserialize, Serialize};

use crate::error::RecordError;

/// A depth capture read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Columns (px).
    pub width_px: u32,
    /// Rows (px).
    pub height_px: u32,
    /// z-depth (m), row-major; 0 where there is no reading.
    pub depth_m: Vec<f32>,
}

/// The calibration of a depth camera (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point, column (px).
    pub cx: f64,
    /// Principal point, row (px).
    pub cy: f64,
    /// Metres per unit of a 16-bit depth PNG [0.001].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_scale_m: Option<f64>,
    /// The table's plane in the camera frame; fitted to each capture when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table_plane: Option<TablePlane>,
    /// A robot's base frame from the camera frame: 4 x 4, row-major, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_from_camera: Option<[[f64; 4]; 4]>,
}

impl Calibration {
    /// The intrinsics.
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics { width_px: self.width, height_px: self.height, fx: self.fx, fy: self.fy, cx: self.cx, cy: self.cy }
    }
}

/// Reads a calibration file, checked.
pub fn read_calibration(path: &Path) -> Result<Calibration, RecordError> {
    let text = std::fs::read_to_string(path).map_err(RecordError::io(path))?;
    let mut cal: Calibration = serde_json::from_str(&text).map_err(|e| {
        RecordError::invalid(
            path,
            format!(
                "not a calibration file ({e}); it is JSON with width, height, fx, fy, cx, cy and optionally \
                 depth_scale_m, table_plane {{normal, height_m}} and base_from_camera (docs/ROBOT.md)"
            ),
        )
    })?;
    cal.intrinsics().check().map_err(|e| RecordError::invalid(path, e.to_string()))?;
    // The plane as given may be of any length and either sign: unit, the camera above it.
    if let Some(p) = cal.table_plane {
        cal.table_plane =
            Some(TablePlane::new(p.normal, p.height_m).map_err(|e| RecordError::invalid(path, e.to_string()))?);
    }
    if let Some(s) = cal.depth_scale_m
        && !(s.is_finite() && s > 0.0)
    {
        return Err(RecordError::invalid(
            path,
            format!("depth_scale_m = {s}: give metres per unit, 0.001 for millimetres"),
        ));
    }
    if let Some(m) = &cal.base_from_camera {
        foldsformer_lab::capture::isometry_of(m).map_err(|e| RecordError::invalid(path, e.to_string()))?;
    }
    Ok(cal)
}

/// Writes a calibration file.
pub fn write_calibration(path: &Path, cal: &Calibration) -> Result<(), RecordError> {
    let text = serde_json::to_string_pretty(cal).map_err(|e| RecordError::invalid(path, e.to_string()))?;
    std::fs::write(path, text + "\n").map_err(RecordError::io(path))
}

fn is_npy(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// Reads a depth capture (module docs); `depth_scale_m` is the metres of one
/// unit of a 16-bit file.
pub fn read_depth(path: &Path, depth_scale_m: f64) -> Result<DepthImage, RecordError> {
    let bytes = std::fs::read(path).map_err(RecordError::io(path))?;
    depth_from_bytes(&bytes, is_npy(path), depth_scale_m).map_err(|why| RecordError::invalid(path, why))
}

/// A float depth value (m) as read: itself where finite and positive, else 0 (no reading).
pub fn depth_of_metres(d: f32) -> f32 {
    if d.is_finite() && d > 0.0 { d } else { 0.0 }
}

/// The largest side of an image read (px).
pub const MAX_SIDE_PX: u32 = 8192;

/// Decodes a PNG, refusing one with a side over `MAX_SIDE_PX` before
/// decoding its pixels (the decoder's own strict limits).
fn decode_png(bytes: &[u8], what: &str) -> Result<image::DynamicImage, String> {
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("not a readable PNG or .npy ({e}): give {what}"))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE_PX);
    limits.max_image_height = Some(MAX_SIDE_PX);
    reader.limits(limits);
    reader.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => format!("the image is too large: at most {MAX_SIDE_PX} px a side"),
        e => format!("not a readable PNG or .npy ({e}): give {what}"),
    })
}

/// A 16-bit depth value in units of `depth_scale_m`, in metres: the one conversion of every reader.
pub fn depth_of_units(units: u16, depth_scale_m: f64) -> f32 {
    (units as f64 * depth_scale_m) as f32
}

/// A depth capture from a file's bytes: a .npy where `npy`, else a PNG.
pub fn depth_from_bytes(bytes: &[u8], npy: bool, depth_scale_m: f64) -> Result<DepthImage, String> {
    if npy {
        let npy = Npy::parse(bytes)?;
        let (h, w) = npy.image_shape()?;
        let depth_m = match npy.dtype.as_str() {
            "<f4" => npy.f32s().map(depth_of_metres).collect(),
            "<u2" => npy.u16s().map(|d| depth_of_units(d, depth_scale_m)).collect(),
            other => return Err(format!("a depth array must be float32 in metres or uint16, this one is {other}")),
        };
        return Ok(DepthImage { width_px: w, height_px: h, depth_m });
    }
    let img = decode_png(bytes, "a 16-bit depth PNG or a .npy array")?;
    if img.color() != image::ColorType::L16 {
        return Err(format!(
            "a depth PNG must be one 16-bit grey channel (depth in millimetres), this one is {:?}; a colour or \
                 8-bit image is not a depth capture",
            img.color()
        ));
    }
    let img = img.to_luma16();
    let (w, h) = img.dimensions();
    let depth_m = img.into_raw().into_iter().map(|d| depth_of_units(d, depth_scale_m)).collect();
    Ok(DepthImage { width_px: w, height_px: h, depth_m })
}

/// Reads a cloth mask (module docs): its size and pixels.
pub fn read_mask(path: &Path) -> Result<(u32, u32, Vec<bool>), RecordError> {
    let bytes = std::fs::read(path).map_err(RecordError::io(path))?;
    mask_from_bytes(&bytes, is_npy(path)).map_err(|why| RecordError::invalid(path, why))
}

/// A cloth mask from a file's bytes: a .npy where `npy`, else a PNG (a
/// pixel is cloth where any colour channel is non-zero).
pub fn mask_from_bytes(bytes: &[u8], npy: bool) -> Result<(u32, u32, Vec<bool>), String> {
    if npy {
        let npy = Npy::parse(bytes)?;
        let (h, w) = npy.image_shape()?;
        let mask: Vec<bool> = match npy.dtype.as_str() {
            "|b1" | "|u1" => npy.data.iter().map(|&b| b != 0).collect(),
            "<u2" => npy.u16s().map(|v| v != 0).collect(),
            "<f4" => npy.f32s().map(|v| v != 0.0 && v.is_finite()).collect(),
            other => return Err(format!("a mask array must be bool, uint8, uint16 or float32, not {other}")),
        };
        return Ok((w, h, mask));
    }
    let img = decode_png(bytes, "the cloth's mask")?;
    let (w, h) = (img.width(), img.height());
    // Non-zero in any colour channel, read at the file's own depth (no 16-bit RGBA copy).
    let mask = match img {
        image::DynamicImage::ImageLuma8(g) => g.into_raw().into_iter().map(|v| v != 0).collect(),
        image::DynamicImage::ImageLuma16(g) => g.into_raw().into_iter().map(|v| v != 0).collect(),
        image::DynamicImage::ImageRgb8(_)
        | image::DynamicImage::ImageRgba8(_)
        | image::DynamicImage::ImageLumaA8(_) => img.to_rgb8().pixels().map(|p| p.0.iter().any(|&c| c != 0)).collect(),
        other => other.to_rgb16().pixels().map(|p| p.0.iter().any(|&c| c != 0)).collect(),
    };
    Ok((w, h, mask))
}

/// Writes a depth capture as a 16-bit PNG in millimetres (0: no reading).
pub fn write_depth_png_mm(path: &Path, depth: &DepthImage) -> Result<(), RecordError> {
    let units: Vec<u16> = depth.depth_m.iter().map(|d| (d * 1000.0).round().clamp(0.0, 65535.0) as u16).collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(depth.width_px, depth.height_px, units)
        .ok_or_else(|| RecordError::invalid(path, "the depth values do not fill the image"))?;
    img.save(path).map_err(|e| RecordError::invalid(path, format!("cannot write the PNG: {e}")))
}

/// Writes a mask as an 8-bit PNG (255 on the cloth).
pub fn write_mask_png(path: &Path, width_px: u32, height_px: u32, mask: &[bool]) -> Result<(), RecordError> {
    let px: Vec<u8> = mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    let img = image::GrayImage::from_raw(width_px, height_px, px)
        .ok_or_else(|| RecordError::invalid(path, "the mask does not fill the image"))?;
    img.save(path).map_err(|e| RecordError::invalid(path, format!("cannot write the PNG: {e}")))
}

/// The bytes of a NumPy .npy file (format 1.0) of `descr` (`<f4`, ...),
/// `shape` (a Python tuple, `(2, 3)`) and the values' little-endian bytes.
pub fn npy_bytes(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // The header ends in a newline at a multiple of 64 bytes from the file's start.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

/// Writes a depth capture as a float32 .npy in metres (0: no reading).
pub fn write_depth_npy(path: &Path, depth: &DepthImage) -> Result<(), RecordError> {
    let data: Vec<u8> = depth.depth_m.iter().flat_map(|d| d.to_le_bytes()).collect();
    let bytes = npy_bytes("<f4", &format!("({}, {})", depth.height_px, depth.width_px), &data);
    std::fs::write(path, bytes).map_err(RecordError::io(path))
}

/// Little-endian float32 values (an .npy's, or a request's raw bytes).
pub fn le_f32s(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// Little-endian uint16 values.
pub fn le_u16s(bytes: &[u8]) -> impl Iterator<Item = u16> + '_ {
    bytes.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]]))
}

/// A NumPy array file (format 1.0 to 3.0), little-endian, C order.
struct Npy<'a> {
    dtype: String,
    shape: Vec<usize>,
    data: &'a [u8],
}

impl<'a> Npy<'a> {
    fn parse(bytes: &'a [u8]) -> Result<Self, String> {
        if !bytes.starts_with(b"\x93NUMPY") || bytes.len() < 10 {
            return Err("not a NumPy .npy file (it does not start with \\x93NUMPY)".into());
        }
        let (header_len, start) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
            v => return Err(format!("a .npy file of format version {v}, which this reader does not know")),
        };
        let header = bytes
            .get(start..start + header_len)
            .and_then(|h| std::str::from_utf8(h).ok())
            .ok_or("the .npy header is cut short or not text")?;
        let field = |key: &str| -> Option<&str> {
            let at = header.find(&format!("'{key}'"))? + key.len() + 2;
            Some(header[at..].trim_start().trim_start_matches(':').trim_start())
        };
        let dtype = field("descr")
            .and_then(|s| s.strip_prefix('\''))
            .and_then(|s| s.split('\'').next())
            .ok_or("the .npy header has no descr")?
            .to_string();
        if field("fortran_order").is_some_and(|s| s.starts_with("True")) {
            return Err("the array is in Fortran order: save it with np.ascontiguousarray(a)".into());
        }
        let shape_text = field("shape")
            .and_then(|s| s.strip_prefix('('))
            .and_then(|s| s.split(')').next())
            .ok_or("the .npy header has no shape")?;
        let shape = shape_text
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>().map_err(|_| format!("the .npy shape ({shape_text}) is not a list of sizes")))
            .collect::<Result<Vec<_>, _>>()?;
        let item = match dtype.as_str() {
            "|b1" | "|u1" => 1,
            "<u2" => 2,
            "<f4" => 4,
            other => {
                return Err(format!(
                    "the array is of type {other}; give float32 metres or uint16 (depth), bool or uint8 (mask)"
                ));
            }
        };
        let data = bytes.get(start + header_len..).ok_or("the .npy header is cut short")?;
        let too_big = || format!("the array's shape {shape:?} is too large for an image");
        let count = shape.iter().try_fold(1usize, |a, &n| a.checked_mul(n)).ok_or_else(too_big)?;
        let size = count.checked_mul(item).ok_or_else(too_big)?;
        if data.len() != size {
            return Err(format!(
                "the array of shape {shape:?} needs {size} bytes of data, the file holds {}",
                data.len()
            ));
        }
        Ok(Self { dtype, shape, data })
    }

    /// (rows, columns) of a 2-D array, or of a 3-D one with one channel.
    fn image_shape(&self) -> Result<(u32, u32), String> {
        match self.shape.as_slice() {
            [h, w] | [h, w, 1] if *h <= MAX_SIDE_PX as usize && *w <= MAX_SIDE_PX as usize => {
                Ok((*h as u32, *w as u32))
            }
            [h, w] | [h, w, 1] => Err(format!("the image is {w} x {h} px: at most {MAX_SIDE_PX} a side")),
            s => Err(format!("the array's shape is {s:?}: give a 2-D image (rows, columns)")),
        }
    }

    fn f32s(&self) -> impl Iterator<Item = f32> + '_ {
        le_f32s(self.data)
    }

    fn u16s(&self) -> impl Iterator<Item = u16> + '_ {
        le_u16s(self.data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
        npy_bytes(descr, shape, data)
    }

    #[test]
    fn npy_depth_in_metres_and_millimetres() -> Result<(), String> {
        let dir = std::env::temp_dir().join(format!("foldsformer-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let f32s: Vec<u8> = [0.8f32, f32::NAN, 0.0, 0.75, 0.7, 0.6].iter().flat_map(|v| v.to_le_bytes()).collect();
        let path = dir.join("depth.npy");
        std::fs::write(&path, npy("<f4", "(2, 3)", &f32s)).map_err(|e| e.to_string())?;
        let d = read_depth(&path, 0.001).map_err(|e| e.to_string())?;
        assert_eq!((d.width_px, d.height_px), (3, 2));
        assert_eq!(d.depth_m, vec![0.8, 0.0, 0.0, 0.75, 0.7, 0.6]);
        let u16s: Vec<u8> = [800u16, 0, 750, 700].iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&path, npy("<u2", "(2, 2)", &u16s)).map_err(|e| e.to_string())?;
        let d = read_depth(&path, 0.001).map_err(|e| e.to_string())?;
        assert_eq!(d.depth_m, vec![0.8, 0.0, 0.75, 0.7]);
        std::fs::write(&path, npy("<f8", "(2, 2)", &[0; 32])).map_err(|e| e.to_string())?;
        let err = read_depth(&path, 0.001).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("float32"), "{err}");
        std::fs::write(&path, npy("<f4", "(2, 2, 3)", &[0; 48])).map_err(|e| e.to_string())?;
        let err = read_depth(&path, 0.001).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("2-D image"), "{err}");
        std::fs::remove_dir_all(&dir).map_err(|e| e.to_string())
    }
}
