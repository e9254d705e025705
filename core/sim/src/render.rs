//! `Renderer`: rasterises the cloth mesh with a z-buffer into the depth
//! image, the cloth mask, a grey shading image and an RGB image for people.
//!
//! Depth is interpolated as 1/depth across each triangle (exact for a
//! pinhole). Shading is two-sided Lambert from per-vertex normals,
//! interpolated across triangles (Gouraud); the grey image is that shade
//! (0..255) on cloth pixels and the mean cloth shade elsewhere, which is
//! what the wrinkle metric reads.

use nalgebra::Vector3;

use crate::camera::Camera;
use crate::cloth::Cloth;

/// The images of one view, row-major, `width_px` x `width_px`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Image width and height (px).
    pub width_px: u32,
    /// Depth along the optical axis (m); the table reads `camera.height_m`.
    pub depth_m: Vec<f32>,
    /// Whether a pixel sees cloth.
    pub mask: Vec<bool>,
    /// Lambert shade (0..255) on cloth, the mean cloth shade elsewhere.
    pub grey: Vec<u8>,
    /// Shaded colour image, 3 bytes a pixel.
    pub rgb: Vec<u8>,
}

impl Frame {
    /// A view made from a depth image and its mask alone (a real capture's,
    /// reprojected): the RGB image colours the cloth by its height above
    /// the table at `table_depth_m`, unshaded; grey is flat.
    pub fn from_depth(width_px: u32, depth_m: Vec<f32>, mask: Vec<bool>, table_depth_m: f32) -> Self {
        let rgb = depth_m
            .iter()
            .zip(&mask)
            .flat_map(|(&d, &m)| {
                let px = if m {
                    let t = ((table_depth_m - d) / COLOUR_SPAN_M).clamp(0.0, 1.0);
                    [0, 1, 2].map(|ch| CLOTH_LOW_RGB[ch] + t * (CLOTH_HIGH_RGB[ch] - CLOTH_LOW_RGB[ch]))
                } else {
                    TABLE_RGB
                };
                px.map(|x| x.clamp(0.0, 255.0) as u8)
            })
            .collect();
        let grey = vec![200; depth_m.len()];
        Self { width_px, depth_m, mask, grey, rgb }
    }

    /// Number of cloth pixels.
    pub fn mask_area_px(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }
}

/// Colours of the RGB image.
const TABLE_RGB: [f32; 3] = [214.0, 208.0, 196.0];
const CLOTH_LOW_RGB: [f32; 3] = [40.0, 92.0, 170.0];
const CLOTH_HIGH_RGB: [f32; 3] = [120.0, 190.0, 245.0];
/// Height over which the cloth colour goes from low to high (m): three layers.
const COLOUR_SPAN_M: f32 = 0.035;

/// Reusable rasteriser state for one camera.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    projected: Vec<[f32; 3]>,
    normals: Vec<Vector3<f32>>,
    shade_px: Vec<f32>,
    height_px: Vec<f32>,
}

impl Renderer {
    /// A renderer for `camera`.
    pub fn new(camera: Camera) -> Self {
        Self { camera, projected: Vec::new(), normals: Vec::new(), shade_px: Vec::new(), height_px: Vec::new() }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Renders the cloth.
    pub fn render(&mut self, cloth: &Cloth) -> Frame {
        let n = self.camera.pixels();
        let mut frame = Frame {
            width_px: self.camera.width_px,
            depth_m: vec![0.0; n],
            mask: vec![false; n],
            grey: vec![0; n],
            rgb: vec![0; 3 * n],
        };
        self.render_into(cloth, &mut frame);
        frame
    }

    /// Renders the cloth into an existing frame of this camera's size.
    pub fn render_into(&mut self, cloth: &Cloth, frame: &mut Frame) {
        let cam = self.camera;
        let w = cam.width_px as usize;
        let n = w * w;
        frame.width_px = cam.width_px;
        frame.depth_m.clear();
        frame.depth_m.resize(n, cam.height_m);
        frame.mask.clear();
        frame.mask.resize(n, false);
        self.shade_px.clear();
        self.shade_px.resize(n, 0.0);
        self.height_px.clear();
        self.height_px.resize(n, 0.0);

        let (f, c) = (cam.focal_px(), cam.center_px());
        self.projected.clear();
        self.projected.extend(cloth.positions.iter().map(|p| {
            let inv_d = 1.0 / (cam.height_m - p.z).max(1e-4);
            [c + f * p.x * inv_d, c + f * p.y * inv_d, inv_d]
        }));
        self.vertex_normals(cloth);
        let light = Vector3::new(-0.35, -0.45, 0.82).normalize();
        let shade: Vec<f32> = self.normals.iter().map(|nrm| 0.3 + 0.7 * nrm.dot(&light).abs()).collect();

        let inv_d_buf = &mut frame.depth_m; // holds 1/depth while rasterising
        let table_inv = 1.0 / cam.height_m;
        inv_d_buf.iter_mut().for_each(|d| *d = table_inv);
        let wf = w as f32;
        for t in cloth.triangles() {
            let [a, b, cc] = [t[0] as usize, t[1] as usize, t[2] as usize];
            let (pa, pb, pc) = (self.projected[a], self.projected[b], self.projected[cc]);
            let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
            if area.abs() < 1e-12 {
                continue;
            }
            let inv_area = 1.0 / area;
            let umin = pa[0].min(pb[0]).min(pc[0]).ceil().max(0.0);
            let umax = pa[0].max(pb[0]).max(pc[0]).floor().min(wf - 1.0);
            let vmin = pa[1].min(pb[1]).min(pc[1]).ceil().max(0.0);
            let vmax = pa[1].max(pb[1]).max(pc[1]).floor().min(wf - 1.0);
            if umin > umax || vmin > vmax {
                continue;
            }
            let (sa, sb, sc) = (shade[a], shade[b], shade[cc]);
            let (za, zb, zc) = (cloth.positions[a].z, cloth.positions[b].z, cloth.positions[cc].z);
            let mut v = vmin;
            while v <= vmax {
                let mut u = umin;
                let row = v as usize * w;
                while u <= umax {
                    // Barycentric weights from edge functions.
                    let l0 = ((pb[0] - u) * (pc[1] - v) - (pb[1] - v) * (pc[0] - u)) * inv_area;
                    let l1 = ((pc[0] - u) * (pa[1] - v) - (pc[1] - v) * (pa[0] - u)) * inv_area;
                    let l2 = 1.0 - l0 - l1;
                    if l0 >= 0.0 && l1 >= 0.0 && l2 >= 0.0 {
                        let inv_d = l0 * pa[2] + l1 * pb[2] + l2 * pc[2];
                        let k = row + u as usize;
                        if inv_d > inv_d_buf[k] || !frame.mask[k] {
                            inv_d_buf[k] = inv_d;
                            frame.mask[k] = true;
                            self.shade_px[k] = l0 * sa + l1 * sb + l2 * sc;
                            self.height_px[k] = l0 * za + l1 * zb + l2 * zc;
                        }
                    }
                    u += 1.0;
                }
                v += 1.0;
            }
        }
        let mut sum = 0.0f32;
        let mut count = 0usize;
        for k in 0..n {
            if frame.mask[k] {
                inv_d_buf[k] = 1.0 / inv_d_buf[k];
                sum += self.shade_px[k];
                count += 1;
            } else {
                inv_d_buf[k] = cam.height_m;
            }
        }
        let mean = if count > 0 { sum / count as f32 } else { 0.5 };
        frame.grey.clear();
        frame.grey.extend((0..n).map(|k| {
            let s = if frame.mask[k] { self.shade_px[k] } else { mean };
            (s.clamp(0.0, 1.0) * 255.0).round() as u8
        }));
        frame.rgb.clear();
        frame.rgb.reserve(3 * n);
        for k in 0..n {
            let px = if frame.mask[k] {
                let t = (self.height_px[k] / COLOUR_SPAN_M).clamp(0.0, 1.0);
                let s = self.shade_px[k];
                [0, 1, 2].map(|ch| (CLOTH_LOW_RGB[ch] + t * (CLOTH_HIGH_RGB[ch] - CLOTH_LOW_RGB[ch])) * s)
            } else {
                TABLE_RGB
            };
            frame.rgb.extend(px.iter().map(|&x| x.clamp(0.0, 255.0) as u8));
        }
    }

    fn vertex_normals(&mut self, cloth: &Cloth) {
        self.normals.clear();
        self.normals.resize(cloth.len(), Vector3::zeros());
        for t in cloth.triangles() {
            let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
            let (pa, pb, pc) = (cloth.positions[a], cloth.positions[b], cloth.positions[c]);
            let nrm = (pb - pa).cross(&(pc - pa));
            self.normals[a] += nrm;
            self.normals[b] += nrm;
            self.normals[c] += nrm;
        }
        for nrm in &mut self.normals {
            let l = nrm.norm();
            *nrm = if l > 1e-12 { *nrm / l } else { Vector3::z() };
        }
    }
}
