//! `Workbench`: the window. A left panel of controls (scene, demonstration,
//! policy), the view in the middle (click a pick point, then a place
//! point), and below it the sub-goal strip, the policy's heatmaps with its
//! chosen action, each particle's error, and the error per step.

use std::path::PathBuf;

use egui::{Color32, ColorImage, Pos2, Sense, Stroke, TextureHandle, TextureOptions, vec2};
use foldsformer_sim::{Camera, ClothShape, ClothSpec, Garment, Task};

use crate::attention::AttentionPanel;
use crate::browser::{EvalBrowser, RunPaths};
use crate::capture_view::CaptureView;
use crate::drop::{Dropped, Drops};
use crate::images;
use crate::recording::{RecordingSettings, Target};
use crate::session::{Event, Job, PolicyStep, Session, View};

/// Where things are found by default, relative to the working directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Paths {
    /// The shipped demonstrations (`demos/TASK`).
    pub demos: PathBuf,
    /// The shipped model.
    pub model: PathBuf,
    /// Where each episode's archive goes (`recordings/RUN-ID/`); `None`: none.
    pub recordings: Option<PathBuf>,
}

impl Default for Paths {
    fn default() -> Self {
        Self {
            demos: PathBuf::from("demos"),
            model: PathBuf::from("demos/model"),
            recordings: Some(PathBuf::from("recordings")),
        }
    }
}

/// The Recording panel's Rerun choices.
#[cfg(not(target_arch = "wasm32"))]
const RERUN_TARGETS: [&str; 5] = ["off", "spawn", "connect", "serve", "save"];

/// The cloth chooser's shape kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Square,
    Rect,
    Tshirt,
    Shorts,
}

/// Which view the window shows (its tabs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shown {
    Workbench,
    Evaluation,
    Capture,
}

/// The window's state; `show` draws it.
pub struct Workbench {
    session: Session,
    paths: Paths,
    camera: Camera,
    // Scene.
    kind: Kind,
    side: usize,
    other_side: usize,
    rotate_deg: f32,
    view: Option<View>,
    view_tex: Option<TextureHandle>,
    /// The view shows the depth image, not the shaded cloth.
    show_depth: bool,
    pending_pick: Option<[f32; 2]>,
    // Demonstration.
    task: Task,
    demo_name: String,
    strip: Vec<Vec<f32>>,
    strip_tex: Vec<TextureHandle>,
    demo: Option<(Task, Vec<Vec<f32>>)>,
    demo_tex: Vec<TextureHandle>,
    // Policy.
    checkpoint: String,
    /// How the policy reads the view: one (the paper's), or ours, quarter
    /// turns or canonical (`--views`; docs/EVALUATION.md).
    views: foldsformer_lab::Views,
    policy: Option<String>,
    steps: Vec<PolicyStep>,
    step_tex: Vec<TextureHandle>,
    errors_tex: Option<TextureHandle>,
    attention: AttentionPanel,
    /// A Run in progress: the actions made when it started, and the task's count.
    running: Option<(usize, usize)>,
    // Recording.
    recording: String,
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    archive_on: bool,
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    rerun_target: &'static str,
    // Messages.
    message: String,
    error: Option<String>,
    // The view shown.
    shown: Shown,
    // The Evaluation browser.
    browser: EvalBrowser,
    eval_dirs: String,
    // Files dropped on the window, and whether the next drop opens as B.
    drops: Drops,
    drop_as_b: bool,
    // The episode the Evaluation view's player showed last frame.
    playing: Option<usize>,
    // The Capture view (`act`'s archives).
    capture: CaptureView,
}

impl std::fmt::Debug for Workbench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workbench").field("message", &self.message).field("error", &self.error).finish_non_exhaustive()
    }
}

fn texture(ctx: &egui::Context, name: &str, width: u32, rgba: &[u8]) -> TextureHandle {
    let w = width as usize;
    ctx.load_texture(name, ColorImage::from_rgba_unmultiplied([w, w], rgba), TextureOptions::NEAREST)
}

impl Workbench {
    /// A workbench on a 50 x 50 square; `repaint` wakes the UI when the
    /// worker has news (`egui::Context::request_repaint`).
    pub fn new(paths: Paths, repaint: impl Fn() + Send + 'static) -> Result<Self, String> {
        let cloth = ClothSpec::square(50);
        let settings = RecordingSettings { archive_dir: paths.recordings.clone(), rerun: Target::Off };
        let session = Session::start(cloth, settings, repaint)?;
        Ok(Self {
            recording: String::new(),
            archive_on: paths.recordings.is_some(),
            rerun_target: "off",
            session,
            checkpoint: paths.model.display().to_string(),
            views: foldsformer_lab::Views::One,
            paths,
            camera: Camera::default(),
            kind: Kind::Square,
            side: 50,
            other_side: 40,
            rotate_deg: 0.0,
            view: None,
            view_tex: None,
            show_depth: false,
            pending_pick: None,
            task: Task::DoubleTriangle,
            demo_name: "my-demonstration".into(),
            strip: Vec::new(),
            strip_tex: Vec::new(),
            demo: None,
            demo_tex: Vec::new(),
            policy: None,
            steps: Vec::new(),
            step_tex: Vec::new(),
            errors_tex: None,
            attention: AttentionPanel::default(),
            running: None,
            message: "click a pick point on the cloth, then a place point".into(),
            error: None,
            browser: EvalBrowser::default(),
            shown: Shown::Workbench,
            eval_dirs: String::new(),
            drops: Drops::default(),
            drop_as_b: false,
            playing: None,
            capture: CaptureView::default(),
        })
    }

    /// Opens evaluation runs (one, or two for A/B) in the Evaluation view and shows it.
    pub fn open_evaluation(&mut self, runs: &[RunPaths]) {
        self.eval_dirs = runs.iter().map(|r| r.dir.display().to_string()).collect::<Vec<_>>().join(", ");
        self.browser.open(runs);
        self.shown = Shown::Evaluation;
    }

    /// Opens an archive of `foldsformer act` in the Capture view and shows it.
    pub fn open_capture(&mut self, path: &std::path::Path) {
        let _ = self.capture.open(path);
        self.shown = Shown::Capture;
        self.message = self.capture.status();
    }

    /// The Capture view.
    pub fn capture(&self) -> &CaptureView {
        &self.capture
    }

    /// Whether the Capture view is the one shown.
    pub fn capture_shown(&self) -> bool {
        self.shown == Shown::Capture
    }

    /// Opens what a drop on the window became: an evaluation run in the
    /// Evaluation view (beside the open one, as B, when "as B" is ticked).
    fn open_dropped(&mut self, dropped: Dropped) {
        match dropped {
            Dropped::Capture(path, episode) => {
                let _ = self.capture.show(&path, *episode);
                self.shown = Shown::Capture;
                self.message = self.capture.status();
            }
            Dropped::Failed(e) => {
                // The message shows in the Evaluation view, or in the Capture view if that is open.
                if self.shown != Shown::Capture {
                    self.shown = Shown::Evaluation;
                }
                self.message = format!("could not open the dropped files: {e}");
            }
            Dropped::Runs(mut runs) => {
                if let [a] = self.browser.sources().as_slice()
                    && self.drop_as_b
                    && runs.len() == 1
                {
                    runs.insert(0, a.clone());
                }
                self.open_evaluation(&runs);
                self.message = match self.browser.status().1 {
                    Some(e) => format!("could not open the dropped files: {e}"),
                    None => {
                        let reports: Vec<String> =
                            self.browser.runs().iter().map(|p| p.display().to_string()).collect();
                        format!("opened the evaluation {}", reports.join(" against "))
                    }
                };
            }
        }
    }

    /// The Evaluation browser.
    pub fn browser(&self) -> &EvalBrowser {
        &self.browser
    }

    /// The Evaluation browser, to drive it (tests, the screenshot).
    pub fn browser_mut(&mut self) -> &mut EvalBrowser {
        &mut self.browser
    }

    /// Continues an archived episode in the workbench: the task's shipped
    /// demonstration as the prompt, the archive's checkpoint (where it is
    /// here; else the one loaded), the archived state; then the Workbench
    /// view, ready to Step.
    pub fn continue_from(&mut self, request: crate::browser::ContinueRequest) {
        if self.demo.as_ref().is_none_or(|(t, _)| *t != request.task) {
            self.demo_name = request.task.name().into();
            self.submit(Job::LoadDemo(self.paths.demos.join(request.task.name())));
        }
        if let Some(ck) = request.checkpoint {
            self.checkpoint = ck.display().to_string();
            self.submit(Job::LoadPolicy(ck));
        } else if self.policy.is_none() {
            self.submit(Job::LoadPolicy(PathBuf::from(&self.checkpoint)));
        }
        self.task = request.task;
        self.submit(Job::Continue(Box::new(request.branch)));
        self.shown = Shown::Workbench;
    }

    /// Whether the next drop of files opens as B, beside the open run.
    pub fn set_drop_as_b(&mut self, on: bool) {
        self.drop_as_b = on;
    }

    /// Shows the Evaluation view (`true`) or the workbench's.
    pub fn show_evaluation(&mut self, on: bool) {
        self.shown = if on { Shown::Evaluation } else { Shown::Workbench };
    }

    /// The worker (tests wait on it).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The sub-goal strip: the flat cloth and the view after each action made.
    pub fn strip(&self) -> &[Vec<f32>] {
        &self.strip
    }

    /// The loaded demonstration's task and frames.
    pub fn demonstration(&self) -> Option<&(Task, Vec<Vec<f32>>)> {
        self.demo.as_ref()
    }

    /// The policy's steps since the reset.
    pub fn policy_steps(&self) -> &[PolicyStep] {
        &self.steps
    }

    /// The last message and the last error.
    pub fn status(&self) -> (&str, Option<&str>) {
        (&self.message, self.error.as_deref())
    }

    /// The demonstration's name field and the task it is saved as.
    pub fn set_demo_target(&mut self, name: &str, task: Task) {
        self.demo_name = name.into();
        self.task = task;
    }

    /// Where the recordings go, as the Recording panel says.
    pub fn recording(&self) -> &str {
        &self.recording
    }

    /// The current view.
    pub fn view(&self) -> Option<&View> {
        self.view.as_ref()
    }

    fn cloth(&self) -> ClothSpec {
        let shape = match self.kind {
            Kind::Square => ClothShape::Square { n: self.side },
            Kind::Rect => ClothShape::Rect { nx: self.side, ny: self.other_side },
            Kind::Tshirt => ClothShape::Garment { garment: Garment::TShirt },
            Kind::Shorts => ClothShape::Garment { garment: Garment::Shorts },
        };
        ClothSpec::new(shape).rotated(self.rotate_deg)
    }

    fn submit(&mut self, job: Job) {
        self.error = None;
        self.session.submit(job);
    }

    /// Depth frames as textures, for a strip.
    fn thumbnails(&self, ctx: &egui::Context, name: &str, frames: &[Vec<f32>]) -> Vec<TextureHandle> {
        frames
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let rgba = images::depth_rgba(f, self.camera.height_m, 0.05);
                texture(ctx, &format!("{name}{k}"), self.camera.width_px, &rgba)
            })
            .collect()
    }

    /// The view's texture: the shaded colour on the cloth and the depth's
    /// grey on the table, or the depth alone (`show_depth`).
    fn draw_view(&mut self, ctx: &egui::Context, v: &View) {
        let grey = images::depth_rgba(&v.depth_m, self.camera.height_m, 0.05);
        let rgba = if self.show_depth {
            grey
        } else {
            let mut rgba = Vec::with_capacity(v.rgb.len() / 3 * 4);
            for (px, g) in v.rgb.chunks_exact(3).zip(grey.chunks_exact(4)) {
                let on_cloth = g[0] > 40;
                rgba.extend_from_slice(&if on_cloth { [px[0], px[1], px[2], 255] } else { [g[0], g[1], g[2], 255] });
            }
            rgba
        };
        match &mut self.view_tex {
            Some(t) => {
                t.set(ColorImage::from_rgba_unmultiplied([v.width_px as usize; 2], &rgba), TextureOptions::NEAREST)
            }
            None => self.view_tex = Some(texture(ctx, "view", v.width_px, &rgba)),
        }
    }

    /// Takes the worker's news.
    fn absorb(&mut self, ctx: &egui::Context) {
        let events = self.session.poll();
        // An animation sends many views between two frames: only the last is drawn.
        let last_view = events.iter().rposition(|e| matches!(e, Event::View(_)));
        for (i, e) in events.into_iter().enumerate() {
            match e {
                Event::View(_) if Some(i) != last_view => {}
                Event::View(v) => {
                    self.draw_view(ctx, &v);
                    // After a reset or an undo: forget the policy's steps past this state.
                    if v.picker.is_none() {
                        let keep = self.steps.iter().take_while(|s| s.step < v.steps).count();
                        if keep < self.steps.len() {
                            self.steps.truncate(keep);
                            self.step_tex.truncate(2 * keep);
                            self.errors_tex = None;
                            self.attention.clear();
                        }
                    }
                    // After a policy step: its particles' errors, drawn into the new view.
                    if let Some(last) = self
                        .steps
                        .last()
                        .filter(|s| v.picker.is_none() && v.steps == s.step + 1 && !s.errors_m.is_empty())
                    {
                        let grey = images::depth_rgba(&v.depth_m, self.camera.height_m, 0.05);
                        let rgba = images::errors_over(&grey, &self.camera, &v.positions, &last.errors_m, 0.05);
                        self.errors_tex = Some(texture(ctx, "errors", v.width_px, &rgba));
                    }
                    self.view = Some(v);
                }
                Event::Strip(frames) => {
                    self.strip_tex = self.thumbnails(ctx, "strip", &frames);
                    self.strip = frames;
                }
                Event::DemoLoaded { task, frames } => {
                    self.demo_tex = self.thumbnails(ctx, "demo", &frames);
                    self.task = task;
                    self.demo = Some((task, frames));
                }
                Event::PolicyLoaded(name) => self.policy = Some(name),
                #[cfg(target_arch = "wasm32")]
                Event::Download { name, bytes } => {
                    if let Err(e) = crate::download::offer(&name, &bytes) {
                        self.error = Some(format!("the browser did not take the download of {name}: {e}"));
                    }
                }
                #[cfg(not(target_arch = "wasm32"))]
                Event::Download { .. } => {}
                Event::Recording(where_) => self.recording = where_,
                Event::Policy(step) => {
                    let w = step.observation.width_px;
                    let grey = images::depth_rgba(&step.observation.depth_m, self.camera.height_m, 0.05);
                    let k = step.step;
                    for (j, heat) in step.heatmaps.iter().enumerate() {
                        let rgba = heat.as_deref().map_or(grey.clone(), |h| images::heat_over(&grey, w, h));
                        self.step_tex.push(texture(ctx, &format!("heat{k}-{j}"), w, &rgba));
                    }
                    self.steps.push(step);
                }
                Event::Done(m) => {
                    self.message = m;
                    self.running = None;
                }
                // A recording's warning may come in the middle of a Run: the
                // bar goes when the worker is idle (`show`).
                Event::Failed(e) => self.error = Some(e),
            }
        }
    }

    /// Draws the window into `ui`.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.absorb(&ctx);
        if !self.session.is_busy() {
            self.running = None;
        }
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        self.drops.receive(dropped, &ctx);
        for d in self.drops.take() {
            self.open_dropped(d);
        }
        egui::Panel::top("modes").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.shown, Shown::Workbench, "Workbench");
                ui.selectable_value(&mut self.shown, Shown::Evaluation, "Evaluation");
                ui.selectable_value(&mut self.shown, Shown::Capture, "Capture");
            });
        });
        if self.shown == Shown::Capture {
            egui::CentralPanel::default().show(ui, |ui| {
                egui::ScrollArea::both().show(ui, |ui| self.capture.ui(ui));
            });
        } else if self.shown == Shown::Evaluation {
            egui::CentralPanel::default().show(ui, |ui| {
                self.evaluation_controls(ui);
                ui.separator();
                egui::ScrollArea::vertical().show(ui, |ui| self.browser.ui(ui));
            });
            if let Some(request) = self.browser.take_request() {
                self.continue_from(request);
            }
            // The message says which episode the player shows (the page's
            // title follows the message).
            let playing = self.browser.selected();
            if playing != self.playing {
                self.playing = playing;
                if let Some(line) = self.browser.playing() {
                    self.message = line;
                }
            }
        } else {
            egui::Panel::left("controls").resizable(true).default_size(280.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
            });
            egui::CentralPanel::default().show(ui, |ui| {
                egui::ScrollArea::both().show(ui, |ui| self.views(ui));
            });
        }
        if self.session.is_busy() {
            ctx.request_repaint_after(std::time::Duration::from_millis(30));
        }
    }

    /// The folder field of the Evaluation view: one run, or two separated
    /// by a comma for A/B.
    fn evaluation_controls(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label(
                "Drop an evaluation's report.json and .mcap archives (or, on the desktop, its folder) on the window to \
                 open it.",
            );
            ui.checkbox(&mut self.drop_as_b, "the next drop opens as B, beside the open run (A/B)");
        });
        // The same height on the desktop and in the browser, so that the
        // browser test's places (app/web/tests/layout.json) hold for both.
        ui.horizontal(|ui| {
            ui.set_min_height(24.0);
            #[cfg(target_arch = "wasm32")]
            ui.label("The browser has no folders: drop the files. On the desktop, `foldsformer gui --eval DIR` opens a folder.");
            #[cfg(not(target_arch = "wasm32"))]
            {
                let label = ui.label("evaluation folders (eval --archive DIR; two, comma-separated, for A/B)");
                ui.add(egui::TextEdit::singleline(&mut self.eval_dirs).desired_width(420.0)).labelled_by(label.id);
                if ui.button("Open").clicked() {
                    let runs: Vec<RunPaths> = self
                        .eval_dirs
                        .split(',')
                        .map(str::trim)
                        .filter(|d| !d.is_empty())
                        .map(|d| RunPaths { dir: PathBuf::from(d), report: None })
                        .collect();
                    self.browser.open(&runs);
                }
            }
        });
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        let busy = self.session.is_busy();
        ui.heading("Scene");
        egui::ComboBox::from_label("cloth").selected_text(format!("{:?}", self.kind)).show_ui(ui, |ui| {
            for k in [Kind::Square, Kind::Rect, Kind::Tshirt, Kind::Shorts] {
                ui.selectable_value(&mut self.kind, k, format!("{k:?}"));
            }
        });
        if matches!(self.kind, Kind::Square | Kind::Rect) {
            ui.add(egui::Slider::new(&mut self.side, 20..=64).text("particles across"));
        }
        if self.kind == Kind::Rect {
            ui.add(egui::Slider::new(&mut self.other_side, 20..=64).text("particles down"));
        }
        ui.add(egui::Slider::new(&mut self.rotate_deg, -180.0..=180.0).text("rotation (deg)"));
        // Where the demonstrator (and a policy trained on its labels) reads
        // this pose, and whether the flat cloth lies wholly in view.
        let cloth = self.cloth();
        let pose = foldsformer_sim::pose::CanonicalPose::of(&cloth.shape, cloth.rotate_deg);
        if pose.turns != 0 {
            ui.label(format!("read as {:.1} deg (pose-canonical labels)", pose.canonical_deg));
        }
        if !foldsformer_lab::Setup::default().sees_whole(&cloth).unwrap_or(true) {
            ui.colored_label(
                egui::Color32::from_rgb(200, 120, 0),
                "the flat cloth does not lie wholly in view: pick a smaller side or another rotation",
            );
        }
        if ui.add_enabled(!busy, egui::Button::new("Reset")).clicked() {
            self.pending_pick = None;
            let cloth = self.cloth();
            self.submit(Job::Reset(cloth));
        }
        ui.separator();
        ui.heading("Demonstration");
        egui::ComboBox::from_label("task").selected_text(self.task.name()).show_ui(ui, |ui| {
            for t in Task::ALL {
                ui.selectable_value(&mut self.task, t, t.name());
            }
        });
        ui.label(format!("{} actions of {} made", self.strip.len().saturating_sub(1), self.task.steps()));
        ui.horizontal(|ui| {
            if ui.add_enabled(!busy, egui::Button::new("Undo")).clicked() {
                self.submit(Job::Undo);
            }
            if ui.add_enabled(!busy, egui::Button::new("Save demonstration")).clicked() {
                let path = self.paths.demos.join(&self.demo_name);
                self.submit(Job::SaveDemo { task: self.task, path });
            }
        });
        let name_label = ui.label("name (saved under demos/)");
        ui.add(egui::TextEdit::singleline(&mut self.demo_name)).labelled_by(name_label.id);
        if ui.add_enabled(!busy, egui::Button::new("Load demonstration")).clicked() {
            let path = self.paths.demos.join(&self.demo_name);
            self.submit(Job::LoadDemo(path));
        }
        ui.horizontal_wrapped(|ui| {
            for t in Task::ALL {
                if ui.add_enabled(!busy, egui::Button::new(format!("demos/{}", t.name()))).clicked() {
                    self.demo_name = t.name().into();
                    self.submit(Job::LoadDemo(self.paths.demos.join(t.name())));
                }
            }
        });
        ui.separator();
        ui.heading("Policy");
        let ck_label = ui.label("checkpoint (a run folder)");
        ui.add(egui::TextEdit::singleline(&mut self.checkpoint)).labelled_by(ck_label.id);
        if ui.add_enabled(!busy, egui::Button::new("Load checkpoint")).clicked() {
            self.submit(Job::LoadPolicy(PathBuf::from(&self.checkpoint)));
        }
        ui.label(self.policy.as_deref().unwrap_or("no checkpoint loaded"));
        ui.horizontal(|ui| {
            if ui.add_enabled(!busy, egui::Button::new("Step")).clicked() {
                self.submit(Job::PolicyStep);
            }
            if ui.add_enabled(!busy, egui::Button::new("Run")).clicked() {
                // The Run's progress: from the actions made to the task's count.
                let total = self.demo.as_ref().map_or(0, |(t, _)| t.steps());
                let made = self.view.as_ref().map_or(0, |v| v.steps);
                self.running = Some((made.min(total), total));
                self.submit(Job::PolicyRun);
            }
            if ui.add_enabled(busy, egui::Button::new("Cancel")).clicked() {
                self.session.cancel();
            }
        });
        use foldsformer_lab::Views;
        let choices = [(Views::One, "as seen"), (Views::Quarter, "quarter turns"), (Views::Canonical, "canonical")];
        let before = self.views;
        let shown = choices.iter().find(|(v, _)| *v == self.views).map_or("?", |(_, n)| *n);
        ui.add_enabled_ui(!busy, |ui| {
            egui::ComboBox::from_label("view (--views)")
                .selected_text(shown)
                .show_ui(ui, |ui| {
                    for (v, name) in choices {
                        ui.selectable_value(&mut self.views, v, name);
                    }
                })
                .response
                .on_hover_text(
                    "as seen: the paper's reading. quarter turns: a rectangle standing outside the network's \
                     window is turned a quarter into it. canonical: the cloth is turned and zoomed into the \
                     paper's rotations and sizes. Chosen on an episode's first view.",
                );
        });
        if self.views != before {
            self.submit(Job::SetViews(self.views));
        }
        ui.separator();
        ui.heading("Recording");
        #[cfg(not(target_arch = "wasm32"))]
        self.recording_controls(ui, busy);
        #[cfg(target_arch = "wasm32")]
        ui.label(
            "In the browser episodes are not archived or streamed (there are no files to write; \
             a saved demonstration is downloaded): the desktop app, `foldsformer gui`, archives \
             every episode and streams to Rerun.",
        );
        ui.label(&self.recording);
        ui.separator();
        if busy {
            match self.running {
                Some((from, total)) if total > from => {
                    let made = self.view.as_ref().map_or(0, |v| v.steps);
                    let done = made.saturating_sub(from).min(total - from);
                    let bar = egui::ProgressBar::new(done as f32 / (total - from) as f32)
                        .text(format!("Run: {} of {total} steps made", from + done));
                    ui.add(bar);
                }
                _ => {
                    ui.add(egui::ProgressBar::new(0.5).animate(true).text("working"));
                }
            }
        }
        ui.label(&self.message);
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(220, 60, 40), e);
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn recording_controls(&mut self, ui: &mut egui::Ui, busy: bool) {
        ui.label("Every episode (from a reset to the next) is archived as MCAP, and streamed to Rerun if chosen.");
        ui.checkbox(&mut self.archive_on, "archive episodes");
        egui::ComboBox::from_label("Rerun").selected_text(self.rerun_target).show_ui(ui, |ui| {
            for t in RERUN_TARGETS {
                ui.selectable_value(&mut self.rerun_target, t, t);
            }
        });
        if ui.add_enabled(!busy, egui::Button::new("Apply")).clicked() {
            let dir = self.paths.recordings.clone().unwrap_or_else(|| PathBuf::from("recordings"));
            match self.rerun_target.parse::<Target>() {
                Ok(rerun) => self.submit(Job::SetRecording(RecordingSettings {
                    archive_dir: self.archive_on.then_some(dir),
                    rerun,
                })),
                Err(e) => self.error = Some(e.to_string()),
            }
        }
    }

    fn views(&mut self, ui: &mut egui::Ui) {
        let w = self.camera.width_px as f32;
        let size = vec2(448.0, 448.0);
        ui.horizontal(|ui| {
            ui.vertical(|ui| {
                ui.horizontal(|ui| {
                    ui.label("View: click a pick point, then a place point");
                    let before = self.show_depth;
                    ui.radio_value(&mut self.show_depth, false, "shaded");
                    ui.radio_value(&mut self.show_depth, true, "depth");
                    if self.show_depth != before
                        && let Some(v) = self.view.take()
                    {
                        self.draw_view(ui.ctx(), &v);
                        self.view = Some(v);
                    }
                });
                if let Some(tex) = &self.view_tex {
                    let r = ui.add(egui::Image::new((tex.id(), size)).sense(Sense::click()).alt_text("view"));
                    let to_px = |p: Pos2| {
                        let l = (p - r.rect.min) / size * w;
                        [l.x - 0.5, l.y - 0.5]
                    };
                    let to_screen = |px: [f32; 2]| r.rect.min + vec2(px[0] + 0.5, px[1] + 0.5) / w * size;
                    let painter = ui.painter_at(r.rect);
                    if let Some((p, holding)) = self.view.as_ref().and_then(|v| v.picker) {
                        let uv = self.camera.pixel_from_world(p);
                        let c = if holding { Color32::RED } else { Color32::GRAY };
                        painter.circle_filled(to_screen([uv.x, uv.y]), 5.0, c);
                    }
                    if let Some(p) = self.pending_pick {
                        painter.circle_stroke(to_screen(p), 6.0, Stroke::new(2.0, Color32::YELLOW));
                    }
                    if r.clicked()
                        && !self.session.is_busy()
                        && let Some(pos) = r.interact_pointer_pos()
                    {
                        let px = to_px(pos);
                        match self.pending_pick.take() {
                            None => {
                                self.pending_pick = Some(px);
                                self.message =
                                    format!("pick at ({:.0}, {:.0}); now click the place point", px[0], px[1]);
                            }
                            Some(pick) => self.submit(Job::Act { pick_px: pick, place_px: px }),
                        }
                    }
                }
                if let Some(v) = &self.view {
                    crate::oblique::show(ui, &v.positions, v.picker, vec2(448.0, 240.0));
                }
            });
            ui.vertical(|ui| self.policy_views(ui));
        });
        if let Some(step) = self.steps.last() {
            ui.separator();
            self.attention.show(ui, step, &self.camera);
            ui.separator();
        }
        ui.label("Sub-goal strip (the flat cloth, then after each action)");
        ui.horizontal_wrapped(|ui| {
            for t in &self.strip_tex {
                ui.add(egui::Image::new((t.id(), vec2(96.0, 96.0))));
            }
        });
        if let Some((task, _)) = &self.demo {
            ui.label(format!("Loaded demonstration: {task}"));
            ui.horizontal_wrapped(|ui| {
                for t in &self.demo_tex {
                    ui.add(egui::Image::new((t.id(), vec2(96.0, 96.0))));
                }
            });
        }
    }

    fn policy_views(&mut self, ui: &mut egui::Ui) {
        let Some(last) = self.steps.last() else {
            ui.label("Policy: load a checkpoint and a demonstration, then Step");
            return;
        };
        let w = self.camera.width_px as f32;
        let size = vec2(224.0, 224.0);
        ui.label(format!(
            "Step {}: pick ({:.0}, {:.0}) -> place ({:.0}, {:.0}) px; mean error after it {:.1} mm",
            last.step + 1,
            last.pick_px[0],
            last.pick_px[1],
            last.place_px[0],
            last.place_px[1],
            last.mean_error_mm
        ));
        let k = self.steps.len() - 1;
        ui.horizontal(|ui| {
            for (j, name) in ["pick heatmap", "place heatmap"].into_iter().enumerate() {
                let Some(tex) = self.step_tex.get(2 * k + j) else { continue };
                let r = ui.add(egui::Image::new((tex.id(), size)).alt_text(name));
                let at = |px: [f32; 2]| r.rect.min + vec2(px[0] + 0.5, px[1] + 0.5) / w * size;
                let painter = ui.painter_at(r.rect);
                painter.arrow(
                    at(last.pick_px),
                    at(last.place_px) - at(last.pick_px),
                    Stroke::new(2.0, Color32::from_rgb(0, 220, 255)),
                );
                painter.circle_stroke(
                    at(if j == 0 { last.pick_px } else { last.place_px }),
                    5.0,
                    Stroke::new(2.0, Color32::WHITE),
                );
            }
        });
        if let Some(tex) = &self.errors_tex {
            ui.label("Each particle's distance to the expert's (green 0, red 50 mm)");
            ui.add(egui::Image::new((tex.id(), size)).alt_text("particle errors"));
        }
        // The error per step, as a small plot.
        let points: Vec<[f64; 2]> =
            self.steps.iter().enumerate().map(|(i, s)| [(i + 1) as f64, s.mean_error_mm]).collect();
        let colour = Color32::from_rgb(220, 80, 40);
        ui.label("Mean particle distance to the expert's after each step");
        egui_plot::Plot::new("error per step")
            .width(224.0)
            .height(110.0)
            .x_axis_label("step")
            .y_axis_label("mean error (mm)")
            .include_x(0.0)
            .include_y(0.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .allow_double_click_reset(false)
            .show(ui, |plot| {
                plot.line(egui_plot::Line::new("mean error after the step", points.clone()).color(colour));
                plot.points(egui_plot::Points::new("steps", points).color(colour).radius(3.0));
            });
    }
}

impl Workbench {
    /// The Attention panel's chosen patch: its cross-attention weights over
    /// the sub-goal frames at the policy's last step.
    pub fn patch_weights(&self) -> Option<Vec<f32>> {
        self.attention.patch_weights(self.steps.last()?, &self.camera)
    }

    /// The chosen patch's space attention over the observation's patches.
    pub fn space_weights(&self) -> Option<Vec<f32>> {
        self.attention.space_weights(self.steps.last()?, &self.camera)
    }
}

impl eframe::App for Workbench {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
}

/// The renderer: OpenGL (glow) by default, wgpu with
/// `FOLDSFORMER_RENDERER=wgpu`. On a machine without a GPU, Mesa's OpenGL
/// rasteriser (llvmpipe) draws the window about 5 times as fast as wgpu on
/// its Vulkan one (docs/BENCHMARKS.md).
#[cfg(not(target_arch = "wasm32"))]
fn renderer() -> Result<eframe::Renderer, String> {
    match std::env::var("FOLDSFORMER_RENDERER").as_deref() {
        Err(_) | Ok("") | Ok("glow") => Ok(eframe::Renderer::Glow),
        Ok("wgpu") => Ok(eframe::Renderer::Wgpu),
        Ok(other) => Err(format!("FOLDSFORMER_RENDERER={other:?}: use wgpu or glow")),
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// Opens the window titled `title` around the app that `wrap` makes of a
/// workbench (blocks until the window is closed).
pub fn open_window<A: eframe::App + 'static>(
    title: &str,
    paths: Paths,
    wrap: impl FnOnce(Workbench) -> A + 'static,
) -> Result<(), String> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1400.0, 900.0]).with_title(title),
        renderer: renderer()?,
        ..Default::default()
    };
    eframe::run_native(
        title,
        options,
        Box::new(move |cc| {
            let ctx = cc.egui_ctx.clone();
            let wb = Workbench::new(paths, move || ctx.request_repaint())?;
            Ok(Box::new(wrap(wb)))
        }),
    )
    .map_err(|e| {
        format!("cannot open the window: {e} (no display? try xvfb-run; no OpenGL? try FOLDSFORMER_RENDERER=wgpu)")
    })
}

/// Opens the workbench (blocks until it is closed).
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native(paths: Paths) -> Result<(), String> {
    run_native_with(paths, &[], None, None)
}

/// Opens the workbench with evaluation runs in its Evaluation view (one, or
/// two for A/B). With `screenshot`: once the runs are open and the first
/// episode chosen, writes a picture of the window to that PNG file and
/// closes (headless under `xvfb-run`). With `capture`, an archive of
/// `foldsformer act` opens in the Capture view.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native_with(
    paths: Paths,
    runs: &[RunPaths],
    capture: Option<PathBuf>,
    screenshot: Option<PathBuf>,
) -> Result<(), String> {
    let runs = runs.to_vec();
    let result = std::sync::Arc::new(std::sync::Mutex::new(None::<Result<(), String>>));
    let written = result.clone();
    let shot = screenshot.clone();
    open_window("Foldsformer workbench", paths, move |mut wb| {
        if !runs.is_empty() {
            wb.open_evaluation(&runs);
            if let Some(k) = wb.browser().order().first().copied() {
                wb.browser_mut().select(k);
            }
        }
        if let Some(path) = &capture {
            wb.open_capture(path);
        }
        Screenshotting { wb, out: shot, frames: 0, asked: false, result: written }
    })?;
    match (screenshot, result.lock().map(|mut r| r.take())) {
        (None, _) => Ok(()),
        (Some(_), Ok(Some(r))) => r,
        (Some(path), _) => Err(format!("the window closed before {} was written", path.display())),
    }
}

/// The workbench, and once it has drawn a few frames, a screenshot of it.
#[cfg(not(target_arch = "wasm32"))]
struct Screenshotting {
    wb: Workbench,
    out: Option<PathBuf>,
    frames: u32,
    asked: bool,
    result: std::sync::Arc<std::sync::Mutex<Option<Result<(), String>>>>,
}

#[cfg(not(target_arch = "wasm32"))]
impl eframe::App for Screenshotting {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.wb.show(ui);
        let Some(out) = self.out.clone() else { return };
        let ctx = ui.ctx().clone();
        self.frames += 1;
        let done = self.result.lock().map(|r| r.is_some()).unwrap_or(true);
        if done {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if self.frames >= 5 && !self.asked && !self.wb.session().is_busy() {
            self.asked = true;
            let result = self.result.clone();
            let wake = ctx.clone();
            ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(move |image| {
                let [w, h] = image.size;
                let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
                let written = image::RgbaImage::from_raw(w as u32, h as u32, rgba)
                    .ok_or_else(|| "the screenshot has the wrong size".to_string())
                    .and_then(|img| img.save(&out).map_err(|e| format!("--screenshot {}: {e}", out.display())));
                if let Ok(mut r) = result.lock() {
                    *r = Some(written);
                }
                wake.request_repaint();
            })));
        }
        ctx.request_repaint();
    }
}
