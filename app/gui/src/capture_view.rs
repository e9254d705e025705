//! The Capture view: an archive of `foldsformer act` (a real depth capture
//! and the decision on it), opened from `gui --capture FILE.mcap` or by
//! dropping the file on the window. Beside each other: the capture as the
//! camera saw it, its cloth mask outlined, with the chosen pick and place
//! at their pixels; the network's view made of it, with the pick or place
//! heatmap over it and the same action. Below, the answer in numbers.

use std::path::{Path, PathBuf};

use egui::{Color32, ColorImage, Stroke, TextureHandle, TextureOptions, vec2};
use foldsformer_record::archive::{ArchivedCapture, ArchivedEpisode};

use crate::images;

/// Which heatmap the network's view shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Overlay {
    /// The pick heatmap.
    #[default]
    Pick,
    /// The place heatmap.
    Place,
    /// None: the view alone.
    None,
}

/// The textures of an open archive.
struct Textures {
    capture: TextureHandle,
    view: [TextureHandle; 3],
}

/// The Capture view's state.
#[derive(Default)]
pub struct CaptureView {
    open: Option<(PathBuf, ArchivedEpisode)>,
    textures: Option<Textures>,
    overlay: Overlay,
    error: Option<String>,
}

impl std::fmt::Debug for CaptureView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CaptureView").field("open", &self.open.as_ref().map(|(p, _)| p)).finish_non_exhaustive()
    }
}

/// The capture's depth as grey (near light), no reading black, the cloth tinted blue.
pub fn capture_rgba(c: &ArchivedCapture) -> Vec<u8> {
    let valid: Vec<f32> = c.depth_m.iter().copied().filter(|d| *d > 0.0).collect();
    let (lo, hi) = valid.iter().fold((f32::INFINITY, 0.0f32), |(lo, hi), &d| (lo.min(d), hi.max(d)));
    let span = (hi - lo).max(1e-3);
    let w = c.width_px as usize;
    c.depth_m
        .iter()
        .enumerate()
        .flat_map(|(i, &d)| {
            if d <= 0.0 {
                return [0, 0, 0, 255];
            }
            let g = 60.0 + 180.0 * ((hi - d) / span).clamp(0.0, 1.0);
            let on = c.mask.get(i).copied().unwrap_or(false);
            // The mask's outline: a cloth pixel with a table neighbour.
            let edge = on
                && [i.wrapping_sub(1), i + 1, i.wrapping_sub(w), i + w].iter().any(|&j| c.mask.get(j) == Some(&false));
            if edge {
                [255, 220, 0, 255]
            } else if on {
                [(g * 0.55) as u8, (g * 0.75) as u8, g.min(255.0) as u8, 255]
            } else {
                [g as u8, g as u8, g as u8, 255]
            }
        })
        .collect()
}

fn point(answer: &serde_json::Value, which: &str, field: &str) -> Option<[f64; 2]> {
    let v = answer.get(which)?.get(field)?;
    Some([v.get(0)?.as_f64()?, v.get(1)?.as_f64()?])
}

impl CaptureView {
    /// Opens `act`'s archive at `path` (on disk, or provided by a drop).
    pub fn open(&mut self, path: &Path) -> Result<(), String> {
        let read = foldsformer_record::files::read(path)
            .map_err(|e| format!("{}: {e}", path.display()))
            .and_then(|b| foldsformer_record::archive::read_archive_bytes(&b, path).map_err(|e| e.to_string()));
        match read {
            Ok(episode) => self.show(path, episode),
            Err(e) => {
                self.error = Some(e.clone());
                Err(e)
            }
        }
    }

    /// Shows `act`'s archive `episode`, read from `path` (a drop reads it once, to know what it is).
    pub fn show(&mut self, path: &Path, episode: ArchivedEpisode) -> Result<(), String> {
        if episode.capture.is_none() || episode.actions.is_empty() {
            let why = format!(
                "{} holds no capture: it is an episode's archive, not one of `foldsformer act` (open an \
                 evaluation's archives with its report.json in the Evaluation view)",
                path.display()
            );
            self.error = Some(why.clone());
            return Err(why);
        }
        self.open = Some((path.to_path_buf(), episode));
        self.textures = None;
        self.error = None;
        Ok(())
    }

    /// The open archive.
    pub fn episode(&self) -> Option<&ArchivedEpisode> {
        self.open.as_ref().map(|(_, e)| e)
    }

    /// One line on what is open.
    pub fn status(&self) -> String {
        match (&self.open, &self.error) {
            (_, Some(e)) => format!("could not open the capture: {e}"),
            (Some((path, e)), None) => format!(
                "capture {}: {} step {}",
                path.display(),
                e.run.task.as_deref().unwrap_or("?"),
                e.run.extra.get("step").map_or("?", String::as_str)
            ),
            (None, None) => "no capture open".into(),
        }
    }

    fn textures(&mut self, ctx: &egui::Context) -> Option<&Textures> {
        if self.textures.is_none() {
            let (path, e) = self.open.as_ref()?;
            let c = e.capture.as_ref()?;
            let obs = e.observations.first()?;
            let capture = ctx.load_texture(
                format!("capture {}", path.display()),
                ColorImage::from_rgba_unmultiplied([c.width_px as usize, c.height_px as usize], &capture_rgba(c)),
                TextureOptions::LINEAR,
            );
            let w = e.width_px;
            // The view coloured by height (as archived), where the archive has it.
            let grey = if obs.rgb.len() == obs.depth_m.len() * 3 {
                obs.rgb.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect()
            } else {
                images::depth_rgba(&obs.depth_m, 0.65, 0.05)
            };
            let heat = |k: usize| -> Vec<u8> {
                match e.heatmaps.first().and_then(|h| h[k].as_ref()) {
                    Some((_, v)) => {
                        let probs: Vec<f32> = v.iter().map(|&b| f32::from(b) / 255.0).collect();
                        images::heat_over(&grey, w, &probs)
                    }
                    None => grey.clone(),
                }
            };
            let view = [heat(0), heat(1), grey.clone()].map(|rgba| {
                ctx.load_texture(
                    format!("capture view {}", path.display()),
                    ColorImage::from_rgba_unmultiplied([w as usize, w as usize], &rgba),
                    TextureOptions::NEAREST,
                )
            });
            self.textures = Some(Textures { capture, view });
        }
        self.textures.as_ref()
    }

    /// Draws the view.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(220, 60, 40), e);
        }
        if self.open.is_none() {
            ui.label(
                "Open an archive of `foldsformer act`: drop its .mcap on the window, or `foldsformer gui --capture FILE.mcap`.",
            );
            return;
        }
        ui.horizontal(|ui| {
            ui.label("heatmap over the network's view:");
            ui.radio_value(&mut self.overlay, Overlay::Pick, "pick");
            ui.radio_value(&mut self.overlay, Overlay::Place, "place");
            ui.radio_value(&mut self.overlay, Overlay::None, "none");
        });
        let overlay = self.overlay;
        let ctx = ui.ctx().clone();
        let Some(tex) = self.textures(&ctx).map(|t| (t.capture.clone(), t.view.clone())) else { return };
        let Some((_, e)) = &self.open else { return };
        let (Some(c), Some(a)) = (e.capture.as_ref(), e.actions.first()) else { return };
        let arrow = Stroke::new(2.5, Color32::from_rgb(0, 220, 255));
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                let scale = (520.0 / c.width_px as f32).min(1.0);
                let size = vec2(c.width_px as f32, c.height_px as f32) * scale;
                ui.label(format!("the capture ({} x {} px), its mask outlined", c.width_px, c.height_px));
                let r = ui.add(egui::Image::new((tex.0.id(), size)).alt_text("capture"));
                let at = |p: [f64; 2]| r.rect.min + vec2(p[0] as f32 + 0.5, p[1] as f32 + 0.5) * scale;
                if let (Some(pick), Some(place)) =
                    (point(&c.answer, "pick", "capture_px"), point(&c.answer, "place", "capture_px"))
                {
                    let painter = ui.painter_at(r.rect);
                    painter.arrow(at(pick), at(place) - at(pick), arrow);
                    painter.circle_stroke(at(pick), 6.0, Stroke::new(2.0, Color32::RED));
                }
            });
            ui.vertical(|ui| {
                let w = e.width_px as f32;
                let size = vec2(336.0, 336.0);
                ui.label("the network's view of it (the simulator's camera: mirrored top to bottom)");
                let k = match overlay {
                    Overlay::Pick => 0,
                    Overlay::Place => 1,
                    Overlay::None => 2,
                };
                let r = ui.add(egui::Image::new((tex.1[k].id(), size)).alt_text("network view"));
                let at = |px: [f32; 2]| r.rect.min + vec2(px[0] + 0.5, px[1] + 0.5) / w * size;
                let painter = ui.painter_at(r.rect);
                painter.arrow(at(a.pick_px), at(a.place_px) - at(a.pick_px), arrow);
                painter.circle_stroke(at(a.pick_px), 6.0, Stroke::new(2.0, Color32::RED));
            });
        });
        let ans = &c.answer;
        let triple = |v: &serde_json::Value| -> String {
            v.as_array().map_or("-".into(), |a| {
                a.iter().map(|x| format!("{:.4}", x.as_f64().unwrap_or(f64::NAN))).collect::<Vec<_>>().join(", ")
            })
        };
        for which in ["pick", "place"] {
            let base =
                ans.get(format!("{which}_base_m")).map_or(String::new(), |b| format!(", base ({}) m", triple(b)));
            ui.label(format!(
                "{which}: capture px ({}), camera ({}) m{base}",
                ans[which]["capture_px"].as_array().map_or("-".into(), |a| a
                    .iter()
                    .map(|x| format!("{:.1}", x.as_f64().unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
                    .join(", ")),
                triple(&ans[which]["camera_m"])
            ));
        }
        ui.label(format!(
            "table plane: camera {:.3} m above it; {} cloth points reprojected, {} pixels filled; preprocessing {:.1} ms, policy {:.1} ms",
            ans["table_plane"]["height_m"].as_f64().unwrap_or(f64::NAN),
            ans["cloth_points"],
            ans["filled_px"],
            ans["preprocess_ms"].as_f64().unwrap_or(f64::NAN),
            ans["policy_ms"].as_f64().unwrap_or(f64::NAN)
        ));
    }
}
