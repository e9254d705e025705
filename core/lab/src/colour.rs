//! Colour maps for what the Rerun stream and the workbench show: particle
//! errors, heights, heatmaps and attention. Each is a few linear stops,
//! documented where it is used.

/// An RGBA colour, 0..255 per channel.
pub type Rgba = [u8; 4];

fn ramp(stops: &[(f32, [f32; 3])], x: f32) -> [u8; 3] {
    let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    let mut rgb = stops[0].1;
    for w in stops.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if x >= a && x <= b {
            let t = if b > a { (x - a) / (b - a) } else { 0.0 };
            rgb = [ca[0] + t * (cb[0] - ca[0]), ca[1] + t * (cb[1] - ca[1]), ca[2] + t * (cb[2] - ca[2])];
            break;
        }
    }
    rgb.map(|c| (c * 255.0).round() as u8)
}

/// Distance to the expert's particle: green at 0, yellow at half of
/// `full_m`, red at `full_m` and beyond.
pub fn error(distance_m: f32, full_m: f32) -> Rgba {
    let [r, g, b] =
        ramp(&[(0.0, [0.10, 0.75, 0.30]), (0.5, [0.95, 0.85, 0.15]), (1.0, [0.85, 0.12, 0.10])], distance_m / full_m);
    [r, g, b, 255]
}

/// Height above the table: dark blue on the table to yellow at `full_m`
/// (about four layers at 40 mm).
pub fn height(z_m: f32, full_m: f32) -> Rgba {
    let [r, g, b] =
        ramp(&[(0.0, [0.17, 0.20, 0.55]), (0.5, [0.13, 0.62, 0.54]), (1.0, [0.99, 0.85, 0.15])], z_m / full_m);
    [r, g, b, 255]
}

/// A heatmap pixel over the depth image: transparent where the map is
/// low, opaque red-yellow at its peak (`value / peak`).
pub fn heat(value: f32, peak: f32) -> Rgba {
    let x = if peak > 0.0 { value / peak } else { 0.0 };
    let [r, g, b] = ramp(&[(0.0, [0.5, 0.0, 0.0]), (0.6, [1.0, 0.2, 0.0]), (1.0, [1.0, 1.0, 0.3])], x);
    let alpha = (x.clamp(0.0, 1.0).sqrt() * 230.0).round() as u8;
    [r, g, b, alpha]
}

/// An attention weight as a grey-to-white-hot colour (`value / peak`).
pub fn attention(value: f32, peak: f32) -> Rgba {
    let x = if peak > 0.0 { value / peak } else { 0.0 };
    let [r, g, b] = ramp(&[(0.0, [0.0, 0.0, 0.0]), (0.5, [0.8, 0.1, 0.4]), (1.0, [1.0, 1.0, 0.8])], x);
    [r, g, b, 255]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_go_green_to_red_and_clamp() {
        assert_eq!(error(0.0, 0.05), [26, 191, 77, 255]);
        assert_eq!(error(0.05, 0.05), [217, 31, 26, 255]);
        assert_eq!(error(1.0, 0.05), error(0.05, 0.05));
        assert_eq!(error(f32::NAN, 0.05), error(0.0, 0.05));
    }

    #[test]
    fn heat_is_clear_at_zero_and_opaque_at_peak() {
        assert_eq!(heat(0.0, 0.2)[3], 0);
        assert_eq!(heat(0.2, 0.2)[3], 230);
        assert_eq!(heat(1.0, 0.0)[3], 0);
    }
}
