//! Line and scatter plots as PNG files, drawn with plotters: a title, axes
//! with their labels and units, tick labels, and a legend naming each
//! labelled series. The text is set in the Ubuntu font egui ships
//! (`epaint_default_fonts`), so no system font is needed.

use std::path::Path;
use std::sync::Once;

use image::RgbImage;
use plotters::prelude::*;

use crate::error::RecordError;

/// One series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its entry in the legend (none: not listed, for example a series
    /// drawn in the colour of a labelled one).
    pub label: Option<String>,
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
    /// Above the plot.
    pub title: String,
    /// The x axis: what and in which unit.
    pub x_label: String,
    /// The y axis: what and in which unit.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// A logarithmic y axis (base 10; non-positive values are left out).
    pub log_y: bool,
}

/// Colours for series, in order.
pub const PALETTE: [[u8; 3]; 6] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75]];

const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (egui's own); a failure here
        // would only leave the text out.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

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

    /// The plot drawn on a `w` x `h` white canvas.
    pub fn render(&self, w: u32, h: u32) -> Result<RgbImage, String> {
        register_font();
        let mut buf = vec![255u8; (w as usize) * (h as usize) * 3];
        self.draw(&mut buf, w, h).map_err(|e| format!("cannot draw the plot: {e}"))?;
        RgbImage::from_raw(w, h, buf).ok_or_else(|| "the plot's buffer has the wrong size".to_string())
    }

    fn draw(&self, buf: &mut [u8], w: u32, h: u32) -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        // On a log axis the values are drawn as log10 and the ticks say 10^v.
        let (x0, mut x1, y0d, y1d) = self.ranges().unwrap_or((0.0, 1.0, 1.0, 10.0));
        let (mut y0, mut y1) = (self.y_of(y0d).unwrap_or(0.0), self.y_of(y1d).unwrap_or(1.0));
        if self.log_y {
            (y0, y1) = (y0.floor(), y1.ceil());
        } else {
            let pad = 0.05 * (y1 - y0).abs().max(1e-9);
            (y0, y1) = (y0 - pad, y1 + pad);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, (FONT, 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let log_y = self.log_y;
        let y_ticks = |v: &f64| {
            if log_y {
                // 0.1, 1, 10: three significant digits, no trailing zeros.
                let t = 10f64.powf(*v);
                let scale = 10f64.powi(2 - t.log10().floor() as i32);
                format!("{}", (t * scale).round() / scale)
            } else {
                format!("{v:.2}")
            }
        };
        let mut mesh = chart.configure_mesh();
        if log_y {
            // One tick a decade (the axis spans whole decades).
            mesh.y_labels((y1 - y0).round() as usize + 1);
        }
        mesh.x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .y_label_formatter(&y_ticks)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let mut legend = false;
        for s in &self.series {
            let color = RGBColor(s.color[0], s.color[1], s.color[2]);
            let pts: Vec<(f64, f64)> = s.points.iter().filter_map(|&(x, y)| self.y_of(y).map(|y| (x, y))).collect();
            let drawn = if s.lines {
                chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?
            } else {
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?
            };
            if let Some(label) = &s.label {
                legend = true;
                let lines = s.lines;
                drawn.label(label.as_str()).legend(
                    move |(x, y)| -> DynElement<'static, BitMapBackend<'_>, (i32, i32)> {
                        if lines {
                            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)).into_dyn()
                        } else {
                            Circle::new((x + 9, y), 4, color.filled()).into_dyn()
                        }
                    },
                );
            }
        }
        if legend {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
        Ok(())
    }

    /// Writes the plot as a PNG file.
    pub fn write_png(&self, path: &Path, w: u32, h: u32) -> Result<(), RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(RecordError::io(dir))?;
        }
        let img = self.render(w, h).map_err(|e| RecordError::invalid(path, e))?;
        img.save(path).map_err(|e| RecordError::invalid(path, format!("cannot write the PNG: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_has_ink_where_its_text_and_series_are() {
        let plot = Plot {
            title: "loss".into(),
            x_label: "step".into(),
            y_label: "loss".into(),
            series: vec![Series {
                label: Some("run".into()),
                points: (0..50).map(|i| (f64::from(i), 1.0 / f64::from(i + 1))).collect(),
                color: PALETTE[3],
                lines: true,
            }],
            log_y: true,
        };
        let img = plot.render(480, 320).unwrap();
        let red = img.pixels().filter(|p| p.0[0] > 150 && p.0[1] < 80 && p.0[2] < 80).count();
        let dark = img.pixels().filter(|p| p.0.iter().all(|c| *c < 90)).count();
        assert!(red > 100, "the series is drawn ({red} red pixels)");
        assert!(dark > 500, "axes, ticks, labels, title and legend are drawn ({dark} dark pixels)");
        // The title is set in the top band, above the chart.
        let top_dark =
            (0..480).flat_map(|x| (0..30).map(move |y| (x, y))).filter(|&(x, y)| img.get_pixel(x, y).0[0] < 90).count();
        assert!(top_dark > 20, "a title ({top_dark} dark pixels at the top)");
    }
}
