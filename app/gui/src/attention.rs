//! The Attention panel: for the policy's last step, pick a block and a head
//! (or the mean), click a patch, and see where that patch looks within the
//! observation (space attention), how it weighs the five sub-goal frames
//! (cross-attention, as a bar each and as maps over the frames), and how the
//! sub-goals at that patch position attend to each other (time
//! self-attention).

use egui::{Color32, Pos2, Rect, Sense, Stroke, TextureHandle, pos2, vec2};
use foldsformer_lab::{AttentionWeights, Head};
use foldsformer_sim::Camera;

use crate::images;
use crate::session::PolicyStep;

/// What the panel shows, and the textures of the last choice.
#[derive(Default)]
pub struct AttentionPanel {
    block: Option<usize>,
    head: Option<Head>,
    patch: Option<usize>,
    /// (step, block, head, patch) the textures were made for.
    made_for: Option<(usize, usize, Head, usize)>,
    space_tex: Option<TextureHandle>,
    cross_tex: Vec<TextureHandle>,
}

impl std::fmt::Debug for AttentionPanel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AttentionPanel").field("block", &self.block).field("patch", &self.patch).finish()
    }
}

/// The patch holding pixel `px` of a `width`-pixel image, on a `grid` x `grid` patch grid.
fn patch_of(px: [f32; 2], width: f32, grid: usize) -> usize {
    let cell = |x: f32| ((x + 0.5) / width * grid as f32).floor().clamp(0.0, (grid - 1) as f32) as usize;
    cell(px[1]) * grid + cell(px[0])
}

impl AttentionPanel {
    /// Forgets the steps' textures (after a reset or an undo).
    pub fn clear(&mut self) {
        self.made_for = None;
        self.space_tex = None;
        self.cross_tex.clear();
    }

    /// The block, head and patch shown for `step` (defaults: the last
    /// block, the mean over heads, the patch of the chosen pick).
    fn choice(&self, w: &AttentionWeights, step: &PolicyStep, width: f32) -> (usize, Head, usize) {
        let block = self.block.filter(|&b| b < w.blocks.len()).unwrap_or(w.blocks.len().saturating_sub(1));
        let head = self.head.filter(|h| matches!(h, Head::One(k) if *k < w.heads)).unwrap_or(Head::Mean);
        let patch = self.patch.filter(|&p| p < w.patches()).unwrap_or_else(|| patch_of(step.pick_px, width, w.grid));
        (block, head, patch)
    }

    /// The chosen patch's cross-attention weights over the sub-goal frames
    /// for `step` (one per frame, summing to 1), if the model has them.
    pub fn patch_weights(&self, step: &PolicyStep, camera: &Camera) -> Option<Vec<f32>> {
        let w = step.weights.as_ref()?;
        let (block, head, patch) = self.choice(w, step, camera.width_px as f32);
        w.cross_row(block, head, patch)
    }

    /// The chosen patch's space attention over the observation's patches.
    pub fn space_weights(&self, step: &PolicyStep, camera: &Camera) -> Option<Vec<f32>> {
        let w = step.weights.as_ref()?;
        let (block, head, patch) = self.choice(w, step, camera.width_px as f32);
        w.space_row(block, head, patch)
    }

    /// Draws the panel for `step`.
    pub fn show(&mut self, ui: &mut egui::Ui, step: &PolicyStep, camera: &Camera) {
        ui.heading("Attention");
        let Some(w) = step.weights.clone() else {
            ui.label("this policy reports no attention");
            return;
        };
        let width = camera.width_px as f32;
        let (block, head, patch) = self.choice(&w, step, width);
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("block").selected_text(format!("block {block}")).show_ui(ui, |ui| {
                for b in 0..w.blocks.len() {
                    if ui.selectable_label(b == block, format!("block {b}")).clicked() {
                        self.block = Some(b);
                    }
                }
            });
            let name = |h: Head| match h {
                Head::Mean => "mean of heads".to_string(),
                Head::One(k) => format!("head {k}"),
            };
            egui::ComboBox::from_label("head").selected_text(name(head)).show_ui(ui, |ui| {
                for h in std::iter::once(Head::Mean).chain((0..w.heads).map(Head::One)) {
                    if ui.selectable_label(h == head, name(h)).clicked() {
                        self.head = Some(h);
                    }
                }
            });
            ui.label(format!(
                "patch {patch} (row {}, column {}): click a map to choose",
                patch / w.grid,
                patch % w.grid
            ));
        });
        let (block, head, patch) = self.choice(&w, step, width);
        self.make_textures(ui.ctx(), &w, step, camera, (block, head, patch));
        let mut clicked = None;
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.label("Space attention over the observation");
                if let Some(tex) = &self.space_tex
                    && let Some(p) = patch_map(ui, tex, vec2(224.0, 224.0), w.grid, patch, "space attention")
                {
                    clicked = Some(p);
                }
            });
            ui.vertical(|ui| {
                ui.label("Cross-attention: each observation patch's weight on each sub-goal frame");
                let row = w.cross_row(block, head, patch);
                ui.horizontal(|ui| {
                    for (s, tex) in self.cross_tex.iter().enumerate() {
                        ui.vertical(|ui| {
                            let alt = format!("cross-attention to sub-goal {s}");
                            if let Some(p) = patch_map(ui, tex, vec2(112.0, 112.0), w.grid, patch, &alt) {
                                clicked = Some(p);
                            }
                            let frame = w.frames.get(s).map_or(String::new(), |k| format!(" (frame {k})"));
                            let weight = row
                                .as_ref()
                                .and_then(|r| r.get(s))
                                .map_or(String::new(), |v| format!(": {:.0} %", v * 100.0));
                            ui.label(format!("sub-goal {s}{frame}{weight}"));
                        });
                    }
                });
                if let Some(r) = &row {
                    bars(ui, r);
                }
                if let Some(m) = w.time_matrix(block, head, patch) {
                    ui.label("Time self-attention among the sub-goals at this patch (row: query)");
                    matrix(ui, &m, w.subgoals);
                } else {
                    ui.label("no time attention in this model");
                }
            });
        });
        if clicked.is_some() {
            self.patch = clicked;
        }
    }

    fn make_textures(
        &mut self,
        ctx: &egui::Context,
        w: &AttentionWeights,
        step: &PolicyStep,
        camera: &Camera,
        (block, head, patch): (usize, Head, usize),
    ) {
        let key = (step.step, block, head, patch);
        if self.made_for == Some(key) {
            return;
        }
        self.made_for = Some(key);
        let opts = egui::TextureOptions::NEAREST;
        let side = camera.width_px as usize;
        let image = |depth: &[f32], map: Option<Vec<f32>>, peak: Option<f32>| {
            let grey = images::depth_rgba(depth, camera.height_m, 0.05);
            let rgba = match map {
                Some(m) => {
                    let peak = peak.unwrap_or_else(|| m.iter().copied().fold(0.0_f32, f32::max));
                    images::heat_over_scaled(&grey, camera.width_px, &m, peak)
                }
                None => grey,
            };
            egui::ColorImage::from_rgba_unmultiplied([side, side], &rgba)
        };
        let space = image(&step.observation.depth_m, w.space_row(block, head, patch), None);
        self.space_tex = Some(ctx.load_texture("attention space", space, opts));
        // The sub-goal maps share one scale, so the frame read most looks hottest.
        let maps: Vec<Option<Vec<f32>>> = (0..w.subgoals).map(|s| w.cross_map(block, head, s)).collect();
        let peak = maps.iter().flatten().flatten().copied().fold(0.0_f32, f32::max);
        self.cross_tex = maps
            .into_iter()
            .enumerate()
            .filter_map(|(s, map)| {
                let frame = step.subgoals.get(s)?;
                Some(ctx.load_texture(format!("attention cross {s}"), image(frame, map, Some(peak)), opts))
            })
            .collect();
    }
}

/// A map image with the chosen patch outlined; returns the patch clicked.
fn patch_map(
    ui: &mut egui::Ui,
    tex: &TextureHandle,
    size: egui::Vec2,
    grid: usize,
    patch: usize,
    alt: &str,
) -> Option<usize> {
    let r = ui.add(egui::Image::new((tex.id(), size)).sense(Sense::click()).alt_text(alt));
    let cell = size.x / grid as f32;
    let min = r.rect.min + vec2((patch % grid) as f32 * cell, (patch / grid) as f32 * cell);
    ui.painter_at(r.rect).rect_stroke(
        Rect::from_min_size(min, vec2(cell, cell)),
        0.0,
        Stroke::new(1.5, Color32::from_rgb(0, 220, 255)),
        egui::StrokeKind::Inside,
    );
    let pos = r.interact_pointer_pos().filter(|_| r.clicked())?;
    let l: Pos2 = ((pos - r.rect.min) / size * grid as f32).to_pos2();
    let at = |x: f32| x.floor().clamp(0.0, (grid - 1) as f32) as usize;
    Some(at(l.y) * grid + at(l.x))
}

/// One bar per weight (0 to 1), labelled with its percentage.
fn bars(ui: &mut egui::Ui, weights: &[f32]) {
    let (rect, _) = ui.allocate_exact_size(vec2(112.0 * weights.len() as f32, 60.0), Sense::hover());
    let painter = ui.painter_at(rect);
    let w = rect.width() / weights.len().max(1) as f32;
    for (k, v) in weights.iter().enumerate() {
        let h = v.clamp(0.0, 1.0) * (rect.height() - 4.0);
        let x = rect.left() + k as f32 * w;
        painter.rect_filled(
            Rect::from_min_max(pos2(x + 8.0, rect.bottom() - h), pos2(x + w - 8.0, rect.bottom())),
            0.0,
            Color32::from_rgb(220, 80, 140),
        );
    }
}

/// An S x S matrix of weights as shaded cells, with the values written in.
fn matrix(ui: &mut egui::Ui, m: &[f32], s: usize) {
    let cell = 36.0;
    let (rect, _) = ui.allocate_exact_size(vec2(cell * s as f32, cell * s as f32), Sense::hover());
    let painter = ui.painter_at(rect);
    let peak = m.iter().copied().fold(0.0_f32, f32::max);
    for (k, v) in m.iter().enumerate() {
        let [r, g, b, _] = foldsformer_lab::colour::attention(*v, peak);
        let min = rect.min + vec2((k % s) as f32 * cell, (k / s) as f32 * cell);
        let cell_rect = Rect::from_min_size(min, vec2(cell, cell));
        painter.rect_filled(cell_rect.shrink(1.0), 0.0, Color32::from_rgb(r, g, b));
        let text = if *v > 0.5 * peak { Color32::BLACK } else { Color32::WHITE };
        painter.text(
            cell_rect.center(),
            egui::Align2::CENTER_CENTER,
            format!("{:.2}", v),
            egui::FontId::proportional(10.0),
            text,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::patch_of;

    #[test]
    fn a_pixel_falls_in_its_patch() {
        assert_eq!(patch_of([0.0, 0.0], 224.0, 7), 0);
        assert_eq!(patch_of([223.0, 223.0], 224.0, 7), 48);
        // Column 2 (64..96 px), row 3 (96..128 px).
        assert_eq!(patch_of([70.0, 100.0], 224.0, 7), 3 * 7 + 2);
    }
}
