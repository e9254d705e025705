//! Pixels the panels draw, as RGBA buffers: depth, heatmaps over depth,
//! particle errors projected into the view. Pure functions (the colour
//! maps are the Rerun stream's, so both show the same colours).

use foldsformer_lab::colour;
use foldsformer_sim::Camera;
use nalgebra::Vector3;

/// Depth as grey: near (cloth) light, the table dark; `range_m` below the
/// camera's table depth maps to white.
pub fn depth_rgba(depth_m: &[f32], table_m: f32, range_m: f32) -> Vec<u8> {
    depth_m
        .iter()
        .flat_map(|&d| {
            let x = ((table_m - d) / range_m).clamp(0.0, 1.0);
            let g = (40.0 + 215.0 * x).round() as u8;
            [g, g, g, 255]
        })
        .collect()
}

/// A heatmap (probabilities, `side` x `side`) blended over a grey depth
/// image of `width` x `width`, sampled to the depth's size.
pub fn heat_over(depth_rgba: &[u8], width: u32, heat: &[f32]) -> Vec<u8> {
    heat_over_scaled(depth_rgba, width, heat, heat.iter().copied().fold(0.0_f32, f32::max))
}

/// `heat_over` with `peak` the value drawn hottest (so that several maps
/// share one scale).
pub fn heat_over_scaled(depth_rgba: &[u8], width: u32, heat: &[f32], peak: f32) -> Vec<u8> {
    let side = (heat.len() as f64).sqrt().round() as u32;
    if side == 0 || (side * side) as usize != heat.len() || depth_rgba.len() != (width * width * 4) as usize {
        return depth_rgba.to_vec();
    }
    let mut out = depth_rgba.to_vec();
    for v in 0..width {
        for u in 0..width {
            let (hu, hv) = (u * side / width, v * side / width);
            let [r, g, b, a] = colour::heat(heat[(hv * side + hu) as usize], peak);
            let i = ((v * width + u) * 4) as usize;
            let t = f32::from(a) / 255.0;
            for (c, h) in out[i..i + 3].iter_mut().zip([r, g, b]) {
                *c = (f32::from(*c) * (1.0 - t) + f32::from(h) * t).round() as u8;
            }
        }
    }
    out
}

/// The particles drawn into the view as dots coloured by their error (m;
/// `full_m` is red), over a grey depth image; the highest particle of a
/// pixel wins.
pub fn errors_over(
    depth_rgba: &[u8],
    camera: &Camera,
    positions: &[Vector3<f32>],
    errors_m: &[f32],
    full_m: f32,
) -> Vec<u8> {
    let w = camera.width_px;
    let mut out = depth_rgba.to_vec();
    if out.len() != (w * w * 4) as usize || errors_m.len() != positions.len() {
        return out;
    }
    let mut top = vec![f32::NEG_INFINITY; (w * w) as usize];
    for (p, &e) in positions.iter().zip(errors_m) {
        if let Some((u, v)) = camera.pixel_index(camera.pixel_from_world(*p)) {
            let k = (v * w + u) as usize;
            if p.z >= top[k] {
                top[k] = p.z;
                out[k * 4..k * 4 + 4].copy_from_slice(&colour::error(e, full_m));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_is_dark_on_the_table_and_light_on_the_cloth() {
        let px = depth_rgba(&[0.65, 0.64, 0.60], 0.65, 0.05);
        assert_eq!(&px[0..4], &[40, 40, 40, 255]);
        assert!(px[4] > 40 && px[4] < px[8]);
        assert_eq!(px[8], 255);
    }

    #[test]
    fn heat_shows_where_the_mass_is() {
        let grey = depth_rgba(&[0.65; 16], 0.65, 0.05);
        let mut heat = vec![0.0; 4];
        heat[3] = 1.0; // bottom-right quarter
        let out = heat_over(&grey, 4, &heat);
        assert_eq!(&out[0..4], &grey[0..4], "no mass, no colour");
        let i = (3 * 4 + 3) * 4;
        assert!(out[i] > 200 && out[i + 2] < 150, "the peak is hot: {:?}", &out[i..i + 4]);
    }
}
