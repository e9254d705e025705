//! The Scene panel's oblique view: the cloth's particles seen from the
//! side and above (elevation 35 degrees), coloured by height, so that
//! layers and lifted parts show that the top-down camera hides.

use egui::{Color32, Pos2, Rect, Sense, Stroke, pos2, vec2};
use foldsformer_lab::colour;
use nalgebra::Vector3;

/// Elevation of the line of sight above the table (rad).
const ELEVATION: f32 = 35.0 * std::f32::consts::PI / 180.0;
/// Half the width of the table shown (m).
const HALF_WIDTH_M: f32 = 0.32;
/// Height drawn hottest (m): about four layers.
const FULL_HEIGHT_M: f32 = 0.04;

/// Screen position of `p` (m, z up) in `rect`, and its distance from the eye.
fn project(p: &Vector3<f32>, rect: Rect) -> (Pos2, f32) {
    let (s, c) = ELEVATION.sin_cos();
    let scale = rect.width() / (2.0 * HALF_WIDTH_M);
    // Seen from the top view's bottom edge (+y, as the camera image has
    // +y down and +x right), tilted down by the elevation.
    let up = p.z * c - p.y * s;
    let depth = -p.y * c - p.z * s;
    (pos2(rect.center().x + p.x * scale, rect.center().y - up * scale), depth)
}

/// Draws the particles (and the picker, if any) in a `size` box.
pub fn show(ui: &mut egui::Ui, positions: &[Vector3<f32>], picker: Option<(Vector3<f32>, bool)>, size: egui::Vec2) {
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_gray(30));
    // The table's outline.
    let corners = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]]
        .map(|[x, y]| project(&Vector3::new(x * HALF_WIDTH_M, y * HALF_WIDTH_M, 0.0), rect).0);
    painter.add(egui::Shape::line(corners.to_vec(), Stroke::new(1.0, Color32::from_gray(90))));
    // Far particles first, so the near ones cover them.
    let mut order: Vec<(f32, Pos2, f32)> = positions
        .iter()
        .map(|p| {
            let (at, depth) = project(p, rect);
            (depth, at, p.z)
        })
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let radius = (rect.width() / 300.0).max(1.0);
    for (_, at, z) in order {
        let [r, g, b, _] = colour::height(z, FULL_HEIGHT_M);
        painter.circle_filled(at, radius, Color32::from_rgb(r, g, b));
    }
    if let Some((p, holding)) = picker {
        let c = if holding { Color32::RED } else { Color32::GRAY };
        painter.circle_filled(project(&p, rect).0, 4.0, c);
    }
    painter.text(
        rect.left_top() + vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!(
            "oblique view, {:.0} deg above the table; colour: height (0 to {:.0} mm)",
            ELEVATION.to_degrees(),
            FULL_HEIGHT_M * 1000.0
        ),
        egui::FontId::proportional(11.0),
        Color32::GRAY,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn higher_is_up_and_nearer_is_lower_on_screen() {
        let rect = Rect::from_min_size(pos2(0.0, 0.0), vec2(400.0, 200.0));
        let (table, _) = project(&Vector3::new(0.0, 0.0, 0.0), rect);
        let (lifted, _) = project(&Vector3::new(0.0, 0.0, 0.05), rect);
        let (near, d_near) = project(&Vector3::new(0.0, 0.2, 0.0), rect);
        let (_, d_far) = project(&Vector3::new(0.0, -0.2, 0.0), rect);
        assert!(lifted.y < table.y, "a lifted particle is drawn higher");
        assert!(near.y > table.y && d_near < d_far, "the near edge is lower and nearer");
    }
}
