//! The Evaluation browser: an `eval` run's episodes in a table that sorts by
//! any column and in two plots (error against rotation and against size;
//! clicking a point selects its episode), and the selected episode stepped
//! on a slider from its archive: each step's view, the pick and place
//! heatmaps with the chosen action, the attention maps as archived, each
//! particle's distance to the demonstrator's after as many steps, and the
//! step's metrics. With a second run of the same configurations (A/B): the
//! paired difference per configuration, and both episodes of the chosen
//! configuration side by side on one slider.
//!
//! Reading an archive never runs the policy; the demonstrator (the
//! reference of every error) is run on the chosen configuration, as the
//! evaluation did.

use std::path::PathBuf;

use egui::{Color32, ColorImage, Stroke, TextureHandle, TextureOptions, vec2};
use foldsformer_lab::{Paired, Setup, expert_states, paired};
use foldsformer_record::archive::ArchivedEpisode;
use foldsformer_record::eval_run::{EvalRun, open_eval_run};
use foldsformer_sim::{Camera, ClothShape};

use crate::images;

/// A run to open: its folder and, if not the one in it, its report.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPaths {
    /// The folder of its archives.
    pub dir: PathBuf,
    /// Its report, if elsewhere or one of several.
    pub report: Option<PathBuf>,
}

/// What "Continue from here" asks of the workbench: the task's shipped
/// demonstration as the prompt, the archive's checkpoint where it is on
/// disk, and the archived state to continue from.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinueRequest {
    /// The evaluation's task.
    pub task: foldsformer_sim::Task,
    /// The checkpoint the archive names, if that folder is here.
    pub checkpoint: Option<PathBuf>,
    /// The state.
    pub branch: crate::session::Branch,
}

/// The table's columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The configuration's index.
    Index,
    /// The cloth's size (a grid's long side; garments 0).
    Size,
    /// Its rotation.
    Rotation,
    /// Mean particle distance to the demonstrator.
    Mean,
    /// Its symmetric variant.
    Symmetric,
    /// IoU of the final masks.
    Iou,
    /// Missed grasps.
    Missed,
    /// A minus B, with two runs.
    Difference,
}

const COLUMNS: [(Column, &str); 8] = [
    (Column::Index, "#"),
    (Column::Size, "size"),
    (Column::Rotation, "rotation (deg)"),
    (Column::Mean, "mean (mm)"),
    (Column::Symmetric, "symmetric (mm)"),
    (Column::Iou, "IoU"),
    (Column::Missed, "missed"),
    (Column::Difference, "A - B (mm)"),
];

/// One run's episode of the chosen configuration, read, with its textures.
struct Side {
    episode: ArchivedEpisode,
    /// Each observation's particles' distance to the demonstrator's after
    /// as many steps (m; observation 0 is the flat start, 0 everywhere).
    errors_m: Vec<Vec<f32>>,
    /// Their means (mm).
    mean_error_mm: Vec<f64>,
    tex: Option<SideTextures>,
}

struct SideTextures {
    /// Each observation: the shaded view, and each particle's error.
    views: Vec<TextureHandle>,
    errors: Vec<TextureHandle>,
    /// Each step: the pick and place heatmaps over the observation.
    heat: Vec<[TextureHandle; 2]>,
    /// Each step: the archived attention maps.
    attention: Vec<Vec<(String, TextureHandle)>>,
}

/// The browser's state; `ui` draws it.
pub struct EvalBrowser {
    camera: Camera,
    setup: Setup,
    runs: Vec<EvalRun>,
    /// A against B, with two runs of the same configurations.
    paired: Option<Paired>,
    sort: (Column, bool),
    selected: Option<usize>,
    sides: Vec<Option<Side>>,
    step: usize,
    notes: Vec<String>,
    error: Option<String>,
    request: Option<ContinueRequest>,
}

impl std::fmt::Debug for EvalBrowser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EvalBrowser")
            .field("runs", &self.runs.len())
            .field("selected", &self.selected)
            .field("step", &self.step)
            .field("error", &self.error)
            .finish_non_exhaustive()
    }
}

impl Default for EvalBrowser {
    fn default() -> Self {
        Self {
            camera: Camera::default(),
            setup: Setup::default(),
            runs: Vec::new(),
            paired: None,
            sort: (Column::Index, false),
            selected: None,
            sides: Vec::new(),
            step: 0,
            notes: Vec::new(),
            error: None,
            request: None,
        }
    }
}

/// A step's archived metrics, short: the mask's area, the highest
/// particle, the frames simulated, whether it settled, the policy's time.
fn metrics_text(m: &serde_json::Value) -> String {
    let mut parts = Vec::new();
    if let Some(a) = m.get("mask_area_px").and_then(serde_json::Value::as_f64) {
        parts.push(format!("mask {a:.0} px"));
    }
    if let Some(h) = m.get("max_height_m").and_then(serde_json::Value::as_f64) {
        parts.push(format!("highest particle {:.1} mm", h * 1000.0));
    }
    if let Some(f) = m.get("frames").and_then(serde_json::Value::as_u64) {
        parts.push(format!("{f} frames"));
    }
    if let Some(s) = m.get("settled").and_then(serde_json::Value::as_bool) {
        parts.push(if s { "settled".into() } else { "not settled".to_string() });
    }
    if let Some(t) = m.get("policy_ms").and_then(serde_json::Value::as_f64) {
        parts.push(format!("policy {t:.0} ms"));
    }
    if parts.is_empty() { m.to_string() } else { parts.join(", ") }
}

/// A grid's long side (particles); garments 0.
fn side_of(shape: &ClothShape) -> usize {
    shape.long_side().unwrap_or(0)
}

impl EvalBrowser {
    /// Opens one run, or two for A/B. What cannot be opened is said in the
    /// window (`status`), which keeps running.
    pub fn open(&mut self, runs: &[RunPaths]) {
        *self = Self::default();
        for r in runs.iter().take(2) {
            match open_eval_run(&r.dir, r.report.as_deref()) {
                Ok(run) => {
                    self.notes.extend(run.notes.iter().cloned());
                    self.runs.push(run);
                }
                Err(e) => {
                    self.error = Some(e.to_string());
                    return;
                }
            }
        }
        if runs.len() > 2 {
            self.notes.push(format!("{} runs given: A/B compares two; the first two are open", runs.len()));
        }
        if let [a, b] = self.runs.as_slice() {
            match paired(&a.report, &b.report) {
                Ok(p) => {
                    self.paired = Some(p);
                    self.sort = (Column::Difference, false);
                }
                Err(e) => {
                    self.error =
                        Some(format!("A/B: {} against {}: {e}", a.report_path.display(), b.report_path.display()));
                    self.runs.truncate(1);
                }
            }
        }
    }

    /// What the player shows, in a line: the configuration and its steps.
    pub fn playing(&self) -> Option<String> {
        let k = self.selected?;
        let c = &self.runs.first()?.report.configs.get(k)?.case;
        let steps: Vec<String> = self
            .sides
            .iter()
            .zip(["A", "B"])
            .map(|(s, name)| match s {
                Some(s) => format!("{name} {} steps", s.episode.actions.len()),
                None => format!("{name} no archive"),
            })
            .collect();
        Some(format!(
            "playing configuration {k}: {} rotated {} deg, seed {} ({})",
            c.cloth,
            c.rotate_deg,
            c.seed,
            steps.join(", ")
        ))
    }

    /// The open runs, as `open` takes them.
    pub fn sources(&self) -> Vec<RunPaths> {
        self.runs.iter().map(|r| RunPaths { dir: r.dir.clone(), report: Some(r.report_path.clone()) }).collect()
    }

    /// The open runs' reports' files.
    pub fn runs(&self) -> Vec<&std::path::Path> {
        self.runs.iter().map(|r| r.report_path.as_path()).collect()
    }

    /// The notes and the last error.
    pub fn status(&self) -> (&[String], Option<&str>) {
        (&self.notes, self.error.as_deref())
    }

    /// The A/B pairing, with two runs.
    pub fn pairing(&self) -> Option<&Paired> {
        self.paired.as_ref()
    }

    /// Sorts the table by `column`, descending or not.
    pub fn sort_by(&mut self, column: Column, descending: bool) {
        self.sort = (column, descending);
    }

    /// The configurations in the table's order.
    pub fn order(&self) -> Vec<usize> {
        let Some(a) = self.runs.first() else { return Vec::new() };
        let mut order: Vec<usize> = (0..a.report.configs.len()).collect();
        let key = |k: usize| -> f64 {
            let c = &a.report.configs[k];
            match self.sort.0 {
                Column::Index => k as f64,
                Column::Size => side_of(&c.case.cloth) as f64,
                Column::Rotation => f64::from(c.case.rotate_deg),
                Column::Mean => c.mean_mm,
                Column::Symmetric => c.symmetric_mm,
                Column::Iou => c.iou,
                Column::Missed => c.missed_grasps as f64,
                Column::Difference => self.difference_mm(k).unwrap_or(f64::NAN),
            }
        };
        order.sort_by(|&x, &y| key(x).total_cmp(&key(y)).then(x.cmp(&y)));
        if self.sort.1 {
            order.reverse();
        }
        order
    }

    /// A's mean distance minus B's on configuration `k` (mm).
    pub fn difference_mm(&self, k: usize) -> Option<f64> {
        let [a, b] = self.runs.as_slice() else { return None };
        Some(a.report.configs.get(k)?.mean_mm - b.report.configs.get(k)?.mean_mm)
    }

    /// The chosen configuration.
    pub fn selected(&self) -> Option<usize> {
        self.selected
    }

    /// The slider's step: observation `step` and, before the last, action `step`.
    pub fn step(&self) -> usize {
        self.step
    }

    /// Moves the slider (clamped to the shortest open episode).
    pub fn set_step(&mut self, step: usize) {
        self.step = step.min(self.last_step());
    }

    fn last_step(&self) -> usize {
        self.sides.iter().flatten().map(|s| s.episode.actions.len()).min().unwrap_or(0)
    }

    /// The chosen configuration's episode of run `run` (0: A, 1: B), as read.
    pub fn episode(&self, run: usize) -> Option<&ArchivedEpisode> {
        self.sides.get(run)?.as_ref().map(|s| &s.episode)
    }

    /// Each observation's mean particle distance to the demonstrator's after as
    /// many steps (mm), for run `run`'s chosen episode.
    pub fn mean_error_mm(&self, run: usize) -> Option<&[f64]> {
        self.sides.get(run)?.as_ref().map(|s| s.mean_error_mm.as_slice())
    }

    /// Run `run`'s chosen episode at the slider's step, as a state to
    /// continue from in the workbench (`None` without one).
    pub fn continue_from(&self, run: usize) -> Option<ContinueRequest> {
        let side = self.sides.get(run)?.as_ref()?;
        let ep = &side.episode;
        let k = self.selected?;
        let step = self.step.min(ep.actions.len());
        let cloth: foldsformer_sim::ClothSpec = serde_json::from_str(&ep.run.cloth).ok()?;
        let parent = self.runs[run].archives.get(k)?.as_ref()?.display().to_string();
        // A network's name is `foldsformer:CHECKPOINT@DIGEST` (and a reading).
        let checkpoint = ep
            .run
            .policy
            .strip_prefix("foldsformer:")
            .and_then(|p| p.rsplit_once('@'))
            .map(|(path, _)| PathBuf::from(path))
            .filter(|p| p.exists());
        Some(ContinueRequest {
            task: self.runs[run].report.task,
            checkpoint,
            branch: crate::session::Branch {
                cloth,
                positions: ep.observations[step].positions.clone(),
                solver_state: ep.observations[step].solver_state.clone(),
                actions: ep.actions[..step].iter().map(|a| (a.pick_px, a.place_px, a.action)).collect(),
                strip: ep.observations[..=step].iter().map(|o| o.depth_m.clone()).collect(),
                parent,
                step,
            },
        })
    }

    /// The "Continue from here" the user asked for, once.
    pub fn take_request(&mut self) -> Option<ContinueRequest> {
        self.request.take()
    }

    /// Chooses configuration `k`: reads each run's archive of it and runs the
    /// demonstrator on it. A missing or broken archive is said, not fatal.
    pub fn select(&mut self, k: usize) {
        let Some(a) = self.runs.first() else { return };
        let Some(result) = a.report.configs.get(k) else { return };
        self.selected = Some(k);
        self.step = 0;
        self.error = None;
        let task = a.report.task;
        let spec = result.case.spec();
        let expert = match expert_states(task, &spec, &self.setup) {
            Ok((states, _)) => states,
            Err(e) => {
                self.error = Some(format!("configuration {k}: the demonstrator cannot fold it: {e}"));
                Vec::new()
            }
        };
        let mut sides = Vec::new();
        let mut errors = Vec::new();
        for run in &self.runs {
            match run.episode(k) {
                Ok(episode) => {
                    let errors_m: Vec<Vec<f32>> = episode
                        .observations
                        .iter()
                        .enumerate()
                        .map(|(s, o)| match s.checked_sub(1).and_then(|i| expert.get(i)) {
                            Some(e) if e.len() == o.positions.len() => {
                                o.positions.iter().zip(e).map(|(p, q)| (p - q).norm()).collect()
                            }
                            _ => vec![0.0; o.positions.len()],
                        })
                        .collect();
                    let mean_error_mm = errors_m
                        .iter()
                        .map(|e| e.iter().map(|&x| f64::from(x)).sum::<f64>() / e.len().max(1) as f64 * 1000.0)
                        .collect();
                    if let Some(why) = &episode.truncated {
                        errors.push(format!(
                            "{}: cut short ({why}): its {} completed steps are shown",
                            run.archives[k].as_ref().map_or_else(String::new, |p| p.display().to_string()),
                            episode.actions.len()
                        ));
                    }
                    sides.push(Some(Side { episode, errors_m, mean_error_mm, tex: None }));
                }
                Err(e) => {
                    errors.push(e.to_string());
                    sides.push(None);
                }
            }
        }
        self.sides = sides;
        if !errors.is_empty() {
            self.error = Some(errors.join("; "));
        }
    }

    fn textures(&self, ctx: &egui::Context, side: &Side, tag: &str) -> SideTextures {
        let w = side.episode.width_px;
        let tex = |name: String, rgba: &[u8]| {
            ctx.load_texture(
                name,
                ColorImage::from_rgba_unmultiplied([w as usize, w as usize], rgba),
                TextureOptions::NEAREST,
            )
        };
        let table_m = self.camera.height_m;
        let mut views = Vec::new();
        let mut errors = Vec::new();
        for (s, o) in side.episode.observations.iter().enumerate() {
            let grey = images::depth_rgba(&o.depth_m, table_m, 0.05);
            let mut shaded = Vec::with_capacity(grey.len());
            for (k, g) in grey.chunks_exact(4).enumerate() {
                let on = o.mask.get(k).copied().unwrap_or(false) && o.rgb.len() >= 3 * k + 3;
                shaded.extend_from_slice(&if on {
                    [o.rgb[3 * k], o.rgb[3 * k + 1], o.rgb[3 * k + 2], 255]
                } else {
                    [g[0], g[1], g[2], 255]
                });
            }
            views.push(tex(format!("{tag}-view-{s}"), &shaded));
            let camera = Camera::new(w).unwrap_or(self.camera);
            let err = images::errors_over(&grey, &camera, &o.positions, &side.errors_m[s], 0.05);
            errors.push(tex(format!("{tag}-errors-{s}"), &err));
        }
        let mut heat = Vec::new();
        let mut attention = Vec::new();
        for (k, maps) in side.episode.heatmaps.iter().enumerate() {
            let grey = images::depth_rgba(&side.episode.observations[k].depth_m, table_m, 0.05);
            let over = |m: &Option<(u32, Vec<u8>)>| match m {
                Some((_, bytes)) => {
                    let probs: Vec<f32> = bytes.iter().map(|&b| f32::from(b) / 255.0).collect();
                    images::heat_over(&grey, w, &probs)
                }
                None => grey.clone(),
            };
            heat.push([
                tex(format!("{tag}-pick-{k}"), &over(&maps[0])),
                tex(format!("{tag}-place-{k}"), &over(&maps[1])),
            ]);
            let maps = side.episode.attention.get(k).map(Vec::as_slice).unwrap_or(&[]);
            attention.push(
                maps.iter()
                    .enumerate()
                    .map(|(j, (name, _side, values))| {
                        let rgba = images::heat_over(&grey, w, values);
                        (name.clone(), tex(format!("{tag}-attention-{k}-{j}"), &rgba))
                    })
                    .collect(),
            );
        }
        SideTextures { views, errors, heat, attention }
    }

    /// Draws the browser.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(220, 60, 40), e);
        }
        for n in &self.notes {
            ui.colored_label(Color32::from_rgb(200, 140, 0), n);
        }
        if self.runs.is_empty() {
            ui.label("Open an evaluation: `foldsformer gui --eval DIR` (DIR as `eval --archive DIR --out DIR/report.json` writes it), or two for A/B.");
            return;
        }
        for (run, name) in self.runs.iter().zip(["A", "B"]) {
            let r = &run.report;
            ui.label(format!(
                "{name}: {} on {}: {} configurations, mean {:.2} +- {:.2} mm (symmetric {:.2}), MIoU {:.3}; {}",
                r.policy,
                r.task,
                r.configs.len(),
                r.mean_mm,
                r.std_mm,
                r.symmetric_mean_mm,
                r.miou,
                run.report_path.display()
            ));
        }
        if let Some(p) = &self.paired {
            ui.label(format!(
                "A - B over {} configurations: {:+.2} mm (standard error {}); A closer on {}, B on {}",
                p.count,
                p.mean_mm,
                p.std_error_mm.map_or("-".into(), |s| format!("{s:.2}")),
                p.a_better,
                p.b_better
            ));
        }
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(560.0);
                self.table_ui(ui);
                self.plots_ui(ui);
            });
            ui.vertical(|ui| self.player_ui(ui));
        });
    }

    fn table_ui(&mut self, ui: &mut egui::Ui) {
        let order = self.order();
        let two = self.runs.len() == 2;
        let a = &self.runs[0];
        let mut clicked_header = None;
        let mut clicked_row = None;
        egui::ScrollArea::vertical().id_salt("episodes").max_height(330.0).show(ui, |ui| {
            egui::Grid::new("episode table").striped(true).num_columns(if two { 9 } else { 8 }).show(ui, |ui| {
                ui.label("cloth");
                for (col, name) in COLUMNS {
                    if col == Column::Difference && !two {
                        continue;
                    }
                    let arrow = match self.sort {
                        (c, false) if c == col => " ^",
                        (c, true) if c == col => " v",
                        _ => "",
                    };
                    if ui.button(format!("{name}{arrow}")).clicked() {
                        clicked_header = Some(col);
                    }
                }
                ui.end_row();
                for &k in &order {
                    let c = &a.report.configs[k];
                    let chosen = self.selected == Some(k);
                    let archived = a.archives.get(k).is_some_and(Option::is_some);
                    let text = format!("{}{}", c.case.cloth, if archived { "" } else { " (no archive)" });
                    if ui.selectable_label(chosen, text).clicked() {
                        clicked_row = Some(k);
                    }
                    ui.label(k.to_string());
                    ui.label(side_of(&c.case.cloth).to_string());
                    ui.label(format!("{}", c.case.rotate_deg));
                    ui.label(format!("{:.2}", c.mean_mm));
                    ui.label(format!("{:.2}", c.symmetric_mm));
                    ui.label(format!("{:.3}", c.iou));
                    ui.label(c.missed_grasps.to_string());
                    if two {
                        ui.label(self.difference_mm(k).map_or("-".into(), |d| format!("{d:+.2}")));
                    }
                    ui.end_row();
                }
            });
        });
        if let Some(col) = clicked_header {
            let descending = self.sort.0 == col && !self.sort.1;
            self.sort = (col, descending);
        }
        if let Some(k) = clicked_row {
            self.select(k);
        }
    }

    fn plots_ui(&mut self, ui: &mut egui::Ui) {
        let mut pick = None;
        ui.horizontal(|ui| {
            for (name, x_label, x_of) in [
                (
                    "error against rotation",
                    "rotation (deg)",
                    (|_: &ClothShape, r: f32| f64::from(r)) as fn(&ClothShape, f32) -> f64,
                ),
                ("error against size", "size (particles; a rectangle's long side)", |c: &ClothShape, _: f32| {
                    side_of(c) as f64
                }),
            ] {
                let series: Vec<Vec<[f64; 2]>> = self
                    .runs
                    .iter()
                    .map(|run| {
                        run.report.configs.iter().map(|c| [x_of(&c.case.cloth, c.case.rotate_deg), c.mean_mm]).collect()
                    })
                    .collect();
                let chosen: Vec<[f64; 2]> = self
                    .selected
                    .into_iter()
                    .flat_map(|k| series.iter().filter_map(move |s| s.get(k).copied()))
                    .collect();
                let r = egui_plot::Plot::new(name)
                    .width(275.0)
                    .height(180.0)
                    .x_axis_label(x_label)
                    .y_axis_label("mean (mm)")
                    .include_y(0.0)
                    .allow_drag(false)
                    .allow_zoom(false)
                    .allow_scroll(false)
                    .allow_boxed_zoom(false)
                    .show(ui, |plot| {
                        for (j, points) in series.iter().enumerate() {
                            let colour = [Color32::from_rgb(40, 120, 220), Color32::from_rgb(220, 110, 30)][j % 2];
                            let label = ["A", "B"][j % 2];
                            plot.points(egui_plot::Points::new(label, points.clone()).color(colour).radius(2.5));
                        }
                        plot.points(
                            egui_plot::Points::new("chosen", chosen.clone())
                                .color(Color32::from_rgb(230, 30, 30))
                                .radius(5.0)
                                .filled(false),
                        );
                    });
                if r.response.clicked()
                    && let Some(at) = r.response.interact_pointer_pos()
                {
                    // The nearest point on screen, within 12 px.
                    let nearest = series
                        .iter()
                        .flat_map(|s| s.iter().enumerate())
                        .map(|(k, p)| {
                            (k, r.transform.position_from_point(&egui_plot::PlotPoint::new(p[0], p[1])).distance(at))
                        })
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    if let Some((k, d)) = nearest
                        && d <= 12.0
                    {
                        pick = Some(k);
                    }
                }
            }
        });
        if let Some(k) = pick {
            self.select(k);
        }
    }

    fn player_ui(&mut self, ui: &mut egui::Ui) {
        let Some(k) = self.selected else {
            ui.label("Choose an episode: click its row, or its point in a plot.");
            return;
        };
        for j in 0..self.sides.len() {
            if self.sides[j].as_ref().is_some_and(|s| s.tex.is_none()) {
                let tex = self.textures(ui.ctx(), self.sides[j].as_ref().expect("checked"), &format!("run{j}-{k}"));
                if let Some(s) = self.sides[j].as_mut() {
                    s.tex = Some(tex);
                }
            }
        }
        let last = self.last_step();
        let a = &self.runs[0].report.configs[k];
        ui.label(format!(
            "Configuration {k}: {} rotated {} deg, seed {}",
            a.case.cloth, a.case.rotate_deg, a.case.seed
        ));
        let mut step = self.step;
        ui.add(egui::Slider::new(&mut step, 0..=last).text("step (observation; its action below)"));
        self.step = step.min(last);
        let step = self.step;
        // One column a run, side by side on the one slider.
        let sides = &self.sides;
        let mut wants = None;
        ui.columns(sides.len().max(1), |columns| {
            for (j, (col, side)) in columns.iter_mut().zip(sides).enumerate() {
                let name = ["A", "B"][j % 2];
                match side {
                    Some(side) => {
                        if col
                            .button(format!("Continue {name} from step {step}"))
                            .on_hover_text(
                                "load this state into the workbench and step a policy, or click an action, from it",
                            )
                            .clicked()
                        {
                            wants = Some(j);
                        }
                        Self::side_ui(col, name, side, step);
                    }
                    None => {
                        col.label(format!("{name}: no archive of this configuration"));
                    }
                }
            }
        });
        if let Some(j) = wants {
            self.request = self.continue_from(j);
        }
    }

    fn side_ui(ui: &mut egui::Ui, name: &str, side: &Side, step: usize) {
        let Some(tex) = &side.tex else { return };
        let ep = &side.episode;
        let side_px = ui.available_width().clamp(112.0, 224.0);
        let size = vec2(side_px, side_px);
        let w = ep.width_px as f32;
        ui.label(format!("{name}: {}", ep.run.policy));
        if let Some(why) = &ep.truncated {
            ui.colored_label(
                Color32::from_rgb(220, 60, 40),
                format!("cut short: {why} ({} steps complete)", ep.actions.len()),
            );
        }
        let action = ep.actions.get(step);
        let view = ui.add(egui::Image::new((tex.views[step].id(), size)).alt_text(format!("{name} view")));
        if let Some(a) = action {
            let at = |px: [f32; 2]| view.rect.min + vec2(px[0] + 0.5, px[1] + 0.5) / w * size;
            ui.painter_at(view.rect).arrow(
                at(a.pick_px),
                at(a.place_px) - at(a.pick_px),
                Stroke::new(2.0, Color32::from_rgb(0, 220, 255)),
            );
            ui.label(format!(
                "action {}: pick ({:.0}, {:.0}) -> place ({:.0}, {:.0}) px, {}",
                step + 1,
                a.pick_px[0],
                a.pick_px[1],
                a.place_px[0],
                a.place_px[1],
                a.grasped.map_or("missed the cloth".to_string(), |p| format!("grasped particle {p}"))
            ));
            ui.horizontal(|ui| {
                for (j, label) in ["pick heatmap", "place heatmap"].into_iter().enumerate() {
                    let r = ui.add(
                        egui::Image::new((tex.heat[step][j].id(), vec2(110.0, 110.0)))
                            .alt_text(format!("{name} {label}")),
                    );
                    let px = if j == 0 { a.pick_px } else { a.place_px };
                    let at = r.rect.min + vec2(px[0] + 0.5, px[1] + 0.5) / w * vec2(110.0, 110.0);
                    ui.painter_at(r.rect).circle_stroke(at, 4.0, Stroke::new(2.0, Color32::WHITE));
                }
            });
            let maps = &tex.attention[step];
            if maps.is_empty() {
                ui.label("no attention maps archived (the policy captured none)");
            } else {
                // The network archives one map a block and sub-goal frame: a row a block.
                let frames = foldsformer_sim::task::SUBGOAL_FRAMES;
                let fits = ((ui.available_width() / 64.0).floor() as usize).max(1);
                let per_row = if maps.len() % frames == 0 && fits >= frames { frames } else { fits };
                ui.label(if per_row == frames {
                    "attention maps, as archived: a row a block, a column a sub-goal (hover for the name)"
                } else {
                    "attention maps, as archived (hover for the name)"
                });
                egui::Grid::new(format!("{name} attention")).spacing(vec2(4.0, 4.0)).show(ui, |ui| {
                    for (j, (map, t)) in maps.iter().enumerate() {
                        ui.add(egui::Image::new((t.id(), vec2(60.0, 60.0))).alt_text(map.clone())).on_hover_text(map);
                        if (j + 1) % per_row == 0 {
                            ui.end_row();
                        }
                    }
                });
            }
            if let Some(m) = ep.metrics.get(step) {
                ui.small(format!("after it: {}", metrics_text(m)));
            }
        } else {
            ui.label(format!("the final state, after {} actions", ep.actions.len()));
        }
        ui.label(format!(
            "each particle's distance to the demonstrator's after {step} steps: mean {:.2} mm (green 0, red 50 mm)",
            side.mean_error_mm[step]
        ));
        ui.add(egui::Image::new((tex.errors[step].id(), size)).alt_text(format!("{name} particle errors")));
    }
}
