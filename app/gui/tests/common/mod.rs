//! What the workbench tests share: driving the window until the worker is
//! idle, and clicking a pixel of the view.

use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use foldsformer_gui::Workbench;

/// Steps the window until the worker is idle and its news is drawn (the
/// first step handles a queued click, which submits the job).
pub fn settle(h: &mut Harness<'static, Workbench>) {
    let start = Instant::now();
    h.step();
    while h.state().session().is_busy() {
        h.step();
        assert!(start.elapsed() < Duration::from_secs(120), "the worker is still busy after 2 minutes");
        std::thread::sleep(Duration::from_millis(20));
    }
    for _ in 0..3 {
        h.step();
    }
}

/// Clicks pixel (u, v) of the 224-pixel view.
pub fn click_view(h: &mut Harness<'static, Workbench>, u: f32, v: f32) {
    let r = h.get_by_label("view").rect();
    click_at(h, r.min + egui::vec2((u + 0.5) / 224.0 * r.width(), (v + 0.5) / 224.0 * r.height()));
}

/// Clicks the window at `p` (logical points) and draws the result.
pub fn click_at(h: &mut Harness<'static, Workbench>, p: egui::Pos2) {
    h.hover_at(p);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: p,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
    }
    h.step();
    h.step();
}

/// Opens the combo box labelled `combo` and picks its entry `entry`.
pub fn choose(h: &mut Harness<'static, Workbench>, combo: &str, entry: &str) {
    h.get_by_label(combo).click();
    h.run();
    h.get_by_label(entry).click();
    h.run();
}
