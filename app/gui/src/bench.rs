//! `foldsformer bench gui`: opens the real window, measures the time from
//! the call to its first drawn frame, then runs pick-and-places by hand
//! (animated; each after an Undo) and measures the frame rate while they
//! animate, and closes.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use crate::app::{Paths, Workbench};

use crate::session::Job;

/// What `bench gui` measured.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GuiBench {
    /// From the call to the end of the first frame (ms).
    pub startup_ms: f64,
    /// Frames drawn while the fold animated.
    pub frames: usize,
    /// How long the fold animated (s).
    pub animation_s: f64,
    /// Median frame interval while it animated (ms).
    pub median_frame_ms: f64,
    /// Median time the window's code took to build a frame while it
    /// animated (ms): the rest of the interval is drawing and presenting.
    pub median_build_ms: f64,
}

/// Pick-and-places the measurement animates, back and forth between two
/// corners of the 50 x 50 square.
const FOLDS: usize = 6;

struct Probe {
    wb: Workbench,
    started: Instant,
    out: Arc<Mutex<GuiBench>>,
    first: bool,
    fold_from: Option<Instant>,
    last: Option<Instant>,
    intervals: Vec<f64>,
    builds: Vec<f64>,
    folds: usize,
    done: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

impl eframe::App for Probe {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let built = Instant::now();
        self.wb.show(ui);
        let now = Instant::now();
        let build_ms = now.duration_since(built).as_secs_f64() * 1000.0;
        let busy = self.wb.session().is_busy();
        if self.first {
            self.first = false;
            if let Ok(mut o) = self.out.lock() {
                o.startup_ms = now.duration_since(self.started).as_secs_f64() * 1000.0;
            }
        }
        match self.fold_from {
            None if !busy && self.wb.view().is_some() => {
                // A corner to the opposite one, on the 50 x 50 square.
                self.wb.session().submit(Job::Act { pick_px: [60.0, 60.0], place_px: [163.0, 163.0] });
                self.folds = 1;
                self.fold_from = Some(now);
                self.last = Some(now);
            }
            Some(_) if busy => {
                if let Some(last) = self.last.replace(now) {
                    self.intervals.push(now.duration_since(last).as_secs_f64() * 1000.0);
                    self.builds.push(build_ms);
                }
            }
            Some(_) if self.done => {}
            Some(_) if self.folds < FOLDS => {
                // The next fold: lay the cloth flat again, then fold it.
                self.wb.session().submit(Job::Undo);
                let (a, b) =
                    if self.folds % 2 == 0 { ([60.0, 60.0], [163.0, 163.0]) } else { ([163.0, 60.0], [60.0, 163.0]) };
                self.wb.session().submit(Job::Act { pick_px: a, place_px: b });
                self.folds += 1;
            }
            Some(from) => {
                self.done = true;
                if let Some(last) = self.last.replace(now) {
                    self.intervals.push(now.duration_since(last).as_secs_f64() * 1000.0);
                }
                let v = std::mem::take(&mut self.intervals);
                if let Ok(mut o) = self.out.lock() {
                    o.frames = v.len();
                    o.animation_s = now.duration_since(from).as_secs_f64();
                    o.median_frame_ms = median(v);
                    o.median_build_ms = median(std::mem::take(&mut self.builds));
                }
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
            None => {}
        }
        ui.ctx().request_repaint();
    }
}

/// Runs the measurement (needs a display: under CI, `xvfb-run`).
pub fn bench_gui(paths: Paths) -> Result<GuiBench, String> {
    let started = Instant::now();
    let out = Arc::new(Mutex::new(GuiBench::default()));
    let o = out.clone();
    crate::app::open_window("Foldsformer workbench (bench)", paths, move |wb| Probe {
        wb,
        started,
        out: o,
        first: true,
        fold_from: None,
        last: None,
        intervals: Vec::new(),
        builds: Vec::new(),
        folds: 0,
        done: false,
    })?;
    let r = out.lock().map(|g| g.clone()).map_err(|_| "the measurement was lost".to_string())?;
    if r.frames < 2 {
        return Err(format!("the window drew {} frames while the fold animated ({r:?})", r.frames));
    }
    Ok(r)
}

/// What `bench gui --eval DIR` measured of the Evaluation view, headless
/// (egui's frames built without a window; drawing them is the renderer's).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BrowserBench {
    /// Episodes in the run.
    pub episodes: usize,
    /// Opening it: the report read, the archives listed, the first frame
    /// built (median of 5, ms).
    pub open_ms: f64,
    /// Choosing an episode: its archive read, the demonstrator run on its
    /// configuration, its textures made and a frame built (median over
    /// the run's first episodes, ms).
    pub select_ms: f64,
    /// A step of the slider once loaded: the frame built (median, ms).
    pub step_ms: f64,
}

/// Measures opening `runs` in the Evaluation view, choosing episodes, and
/// stepping the slider.
pub fn bench_browser(runs: &[crate::browser::RunPaths]) -> Result<BrowserBench, String> {
    use crate::browser::EvalBrowser;
    let ctx = egui::Context::default();
    let frame = |b: &mut EvalBrowser| {
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1400.0, 900.0))),
            ..Default::default()
        };
        let _ = ctx.run_ui(input, |ui| {
            egui::CentralPanel::default().show(ui, |ui| egui::ScrollArea::vertical().show(ui, |ui| b.ui(ui)));
        });
    };
    let mut browser = EvalBrowser::default();
    let mut open = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        browser.open(runs);
        frame(&mut browser);
        open.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    if let (_, Some(e)) = browser.status() {
        return Err(e.to_string());
    }
    let order = browser.order();
    let mut select = Vec::new();
    let mut step = Vec::new();
    for &k in order.iter().take(5) {
        let t = Instant::now();
        browser.select(k);
        frame(&mut browser);
        select.push(t.elapsed().as_secs_f64() * 1000.0);
        for s in 0..=browser.episode(0).map_or(0, |e| e.actions.len()) {
            let t = Instant::now();
            browser.set_step(s);
            frame(&mut browser);
            step.push(t.elapsed().as_secs_f64() * 1000.0);
        }
    }
    Ok(BrowserBench { episodes: order.len(), open_ms: median(open), select_ms: median(select), step_ms: median(step) })
}
