//! Line and scatter plots as PNG files, drawn by our own code (no font:
//! axes, grid and tick marks only; the document that shows a plot says
//! what its axes are and their ranges, which `Plot::ranges` gives).

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::error::RecordError;

/// One series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: [u8; 3],
    /// Joined by lines (else drawn as dots).
    pub lines: bool,
}

/// A plot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plot {
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// A logarithmic y axis (base 10; non-positive values are left out).
    pub log_y: bool,
}

/// Colours for series, in order.
pub const PALETTE: [[u8; 3]; 6] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75]];

impl Plot {
    fn y_of(&self, y: f64) -> Option<f64> {
        if self.log_y { (y > 0.0).then(|| y.log10()) } else { y.is_finite().then_some(y) }
    }

    /// (x min, x max, y min, y max) over every point, y in data units.
    pub fn ranges(&self) -> Option<(f64, f64, f64, f64)> {
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter_map(|&(x, y)| self.y_of(y).map(|_| (x, y)))
            .filter(|(x, _)| x.is_finite())
            .collect();
        let (x0, x1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        (!pts.is_empty()).then_some((x0, x1, y0, y1))
    }

    /// The plot drawn on a `w` x `h` white canvas: a frame, 10 grid lines a
    /// side (decades on a log axis), the series.
    pub fn render(&self, w: u32, h: u32) -> RgbImage {
        let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
        let (l, r, t, b) = (40.0, w as f64 - 20.0, 20.0, h as f64 - 40.0);
        let Some((x0, mut x1, y0d, y1d)) = self.ranges() else { return img };
        let (mut y0, mut y1) = (self.y_of(y0d).unwrap_or(0.0), self.y_of(y1d).unwrap_or(1.0));
        if self.log_y {
            (y0, y1) = (y0.floor(), y1.ceil());
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let px = |x: f64| l + (x - x0) / (x1 - x0) * (r - l);
        let py = |y: f64| b - (y - y0) / (y1 - y0) * (b - t);
        let grid = Rgb([225, 225, 225]);
        let lines = if self.log_y { (y1 - y0) as usize } else { 10 };
        for k in 0..=lines {
            let y = b - (b - t) * k as f64 / lines as f64;
            line(&mut img, (l, y), (r, y), grid);
        }
        for k in 0..=10 {
            let x = l + (r - l) * k as f64 / 10.0;
            line(&mut img, (x, t), (x, b), grid);
        }
        let ink = Rgb([0, 0, 0]);
        for (a, c) in [((l, t), (r, t)), ((r, t), (r, b)), ((r, b), (l, b)), ((l, b), (l, t))] {
            line(&mut img, a, c, ink);
        }
        for s in &self.series {
            let pts: Vec<(f64, f64)> =
                s.points.iter().filter_map(|&(x, y)| self.y_of(y).map(|y| (px(x), py(y)))).collect();
            let c = Rgb(s.color);
            if s.lines {
                for p in pts.windows(2) {
                    line(&mut img, p[0], p[1], c);
                }
            } else {
                for &(x, y) in &pts {
                    for dy in -2..=2 {
                        for dx in -2..=2 {
                            put(&mut img, x + f64::from(dx), y + f64::from(dy), c);
                        }
                    }
                }
            }
        }
        img
    }

    /// Writes the plot as a PNG file.
    pub fn write_png(&self, path: &Path, w: u32, h: u32) -> Result<(), RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(RecordError::io(dir))?;
        }
        self.render(w, h).save(path).map_err(|e| RecordError::invalid(path, format!("cannot write the PNG: {e}")))
    }
}

fn put(img: &mut RgbImage, x: f64, y: f64, c: Rgb<u8>) {
    if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let n = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        put(img, a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t, c);
    }
}
