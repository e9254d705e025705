//! Augmentation of the observation frame (SPEC section 8): a rotation by
//! a whole number of degrees about the image centre and a shift by whole
//! pixels, with the labels moved alike; and the Gaussian targets. (Readings
//! of ours also zoom: `Motion::scale`, 1 in training.)

use rand::Rng;

use crate::train::samples::Label;

/// An image motion: rotate by `deg` and zoom by `scale` about the centre,
/// then shift. Training's are rigid (`scale` 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Rotation (degrees, counter-clockwise as seen in the image with rows going down).
    pub deg: f32,
    /// Shift (px, columns then rows).
    pub shift: [f32; 2],
    /// Zoom (lengths in the result over lengths in the source; 1: none).
    pub scale: f32,
}

impl Motion {
    /// No motion.
    pub const IDENTITY: Motion = Motion { deg: 0.0, shift: [0.0, 0.0], scale: 1.0 };

    /// A turn by `deg` about the centre.
    pub const fn turn(deg: f32) -> Self {
        Self { deg, shift: [0.0, 0.0], scale: 1.0 }
    }

    /// A shift by `shift` px.
    pub const fn shifted(shift: [f32; 2]) -> Self {
        Self { deg: 0.0, shift, scale: 1.0 }
    }

    /// A turn by `deg` and a zoom by `scale` about `pivot` (px, columns
    /// then rows) of an `n` px image: `pivot` stays where it is.
    pub fn about(pivot: [f32; 2], deg: f32, scale: f32, n: usize) -> Self {
        let spin = Self { deg, shift: [0.0, 0.0], scale };
        let moved = spin.apply(pivot, n);
        Self { shift: [pivot[0] - moved[0], pivot[1] - moved[1]], ..spin }
    }

    /// The same motion of the same picture at `to` px instead of `from`
    /// (the shift scaled; turns and zooms are about the centre).
    pub fn resized(self, from: usize, to: usize) -> Self {
        let k = to as f32 / from as f32;
        Self { shift: self.shift.map(|s| s * k), ..self }
    }

    /// A draw: integer degrees in [-max_deg, max_deg], integer shifts in
    /// [-max_shift, max_shift].
    pub fn draw(rng: &mut impl Rng, max_deg: u32, max_shift: u32) -> Self {
        let (d, s) = (max_deg as i32, max_shift as i32);
        Self {
            deg: rng.random_range(-d..=d) as f32,
            shift: [rng.random_range(-s..=s) as f32, rng.random_range(-s..=s) as f32],
            scale: 1.0,
        }
    }

    /// Where pixel `p` of the source lands.
    pub fn apply(&self, p: [f32; 2], n: usize) -> [f32; 2] {
        let c = (n as f32 - 1.0) / 2.0;
        let (s, co) = self.deg.to_radians().sin_cos();
        let (x, y) = (p[0] - c, p[1] - c);
        let k = self.scale;
        [k * (co * x - s * y) + c + self.shift[0], k * (s * x + co * y) + c + self.shift[1]]
    }

    /// Where pixel `q` of the result came from.
    fn invert(&self, q: [f32; 2], n: usize) -> [f32; 2] {
        let c = (n as f32 - 1.0) / 2.0;
        let (s, co) = self.deg.to_radians().sin_cos();
        let (x, y) = (q[0] - self.shift[0] - c, q[1] - self.shift[1] - c);
        let k = self.scale;
        [(co * x + s * y) / k + c, (-s * x + co * y) / k + c]
    }

    /// The frame (`n` square, row-major) moved: bilinear sampling, the
    /// table (0) outside the source. The identity returns the frame unchanged.
    pub fn warp(&self, frame: &[f32], n: usize) -> Vec<f32> {
        if *self == Self::IDENTITY {
            return frame.to_vec();
        }
        sample(frame, n, |q| self.invert(q, n))
    }

    /// The inverse of `warp`: a map of the moved frame (a heatmap the
    /// network read off it) brought back onto the source frame, 0 where
    /// the motion took that pixel outside. The identity returns it unchanged.
    pub fn pull_back(&self, map: &[f32], n: usize) -> Vec<f32> {
        if *self == Self::IDENTITY {
            return map.to_vec();
        }
        sample(map, n, |p| self.apply(p, n))
    }

    /// The label moved alike, kept inside the image.
    pub fn label(&self, l: &Label, n: usize) -> Label {
        let clamp = |p: [f32; 2]| p.map(|c| c.clamp(0.0, n as f32 - 1.0));
        Label { pick_px: clamp(self.apply(l.pick_px, n)), place_px: clamp(self.apply(l.place_px, n)) }
    }
}

/// Each pixel `q` of the result is `frame` (`n` square) read bilinearly at
/// `from(q)`, 0 outside it.
fn sample(frame: &[f32], n: usize, from: impl Fn([f32; 2]) -> [f32; 2]) -> Vec<f32> {
    let at = |u: isize, v: isize| {
        if u < 0 || v < 0 || u >= n as isize || v >= n as isize { 0.0 } else { frame[v as usize * n + u as usize] }
    };
    let mut out = vec![0.0; n * n];
    for v in 0..n {
        for u in 0..n {
            let [x, y] = from([u as f32, v as f32]);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let (i, j) = (x0 as isize, y0 as isize);
            out[v * n + u] = (1.0 - fy) * ((1.0 - fx) * at(i, j) + fx * at(i + 1, j))
                + fy * ((1.0 - fx) * at(i, j + 1) + fx * at(i + 1, j + 1));
        }
    }
    out
}

/// A target heatmap: a Gaussian of peak 1 and standard deviation `sigma_px`
/// centred on `p`, `n` square, row-major.
pub fn gaussian(p: [f32; 2], sigma_px: f32, n: usize) -> Vec<f32> {
    let k = -0.5 / (sigma_px * sigma_px);
    let gx: Vec<f32> = (0..n).map(|u| ((u as f32 - p[0]).powi(2) * k).exp()).collect();
    let gy: Vec<f32> = (0..n).map(|v| ((v as f32 - p[1]).powi(2) * k).exp()).collect();
    let mut out = Vec::with_capacity(n * n);
    for y in &gy {
        out.extend(gx.iter().map(|x| x * y));
    }
    out
}

/// A length at 224 px scaled to `n` px.
pub fn scaled(px_at_224: f64, n: usize) -> f64 {
    px_at_224 * n as f64 / 224.0
}
