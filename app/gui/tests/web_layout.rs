//! The browser test (app/web/tests/browser.mjs) clicks the window's canvas
//! at fixed places: the buttons' centres, pixels of the view, and reads the
//! pick heatmap back from a screenshot. Those places are this harness's
//! for the same 1300 x 900 window, less the 8 px margin the harness draws
//! around the window, and they live in app/web/tests/layout.json. This test
//! finds them again and fails when the window's layout moved, so that a
//! change to the window is caught here (seconds, no browser) rather than by
//! the browser test in CI. `UPDATE_LAYOUT=1` rewrites the file.

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use foldsformer_gui::Workbench;
use foldsformer_gui::app::Paths;

#[allow(dead_code)]
mod common;
use common::settle;
#[path = "support/dropped.rs"]
mod dropped;
#[path = "support/evaluate.rs"]
mod evaluate;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The margin the harness draws around the window (logical px).
const MARGIN: f32 = 8.0;

/// The buttons the browser test clicks.
const BUTTONS: [&str; 6] =
    ["Reset", "Save demonstration", "demos/double-triangle", "Load checkpoint", "Step", "Evaluation"];

fn centre(h: &Harness<'static, Workbench>, label: &str) -> [i64; 2] {
    let c = h.get_by_label(label).rect().center();
    [(c.x - MARGIN).round() as i64, (c.y - MARGIN).round() as i64]
}

fn rect(h: &Harness<'static, Workbench>, label: &str) -> serde_json::Value {
    let r = h.get_by_label(label).rect();
    serde_json::json!({
        "x": (r.min.x - MARGIN).round() as i64,
        "y": (r.min.y - MARGIN).round() as i64,
        "width": r.width().round() as i64,
        "height": r.height().round() as i64,
    })
}

#[test]
fn the_places_the_browser_test_clicks_are_where_the_window_draws_them() {
    let paths = Paths { demos: root().join("demos"), model: root().join("demos/model"), recordings: None };
    let wb = Workbench::new(paths, || {}).unwrap();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1300.0, 900.0))
        .build_ui_state(|ui, wb: &mut Workbench| wb.show(ui), wb);
    settle(&mut h);
    let mut buttons = serde_json::Map::new();
    for b in BUTTONS {
        buttons.insert(b.to_string(), serde_json::json!(centre(&h, b)));
    }
    let view = rect(&h, "view");
    h.get_by_label("demos/double-triangle").click();
    settle(&mut h);
    h.get_by_label("Load checkpoint").click();
    settle(&mut h);
    h.get_by_label("Step").click();
    settle(&mut h);
    assert_eq!(h.state().policy_steps().len(), 1, "{:?}", h.state().status());
    let pick_heatmap = rect(&h, "pick heatmap");
    // The Evaluation view with a run dropped on it, as the browser test
    // drops one (browser.rs makes it the same way): its first row.
    h.get_by_label("Evaluation").click();
    h.run();
    let dir = std::env::temp_dir().join(format!("foldsformer-web-layout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let case =
        foldsformer_lab::EvalCase { cloth: foldsformer_sim::ClothShape::Square { n: 50 }, rotate_deg: 30.0, seed: 0 };
    evaluate::evaluate_into(&root(), &dir, "demos/model", &[case.clone()]);
    dropped::drop_files(&mut h, &dir, |_| true);
    assert!(h.state().status().0.starts_with("opened the evaluation"), "{:?}", h.state().status());
    let first_row = centre(&h, &case.cloth.to_string());
    let _ = std::fs::remove_dir_all(&dir);
    let found = serde_json::json!({
        "window": [1300, 900],
        "buttons": buttons,
        "view": view,
        "pick_heatmap": pick_heatmap,
        "evaluation_first_row": first_row,
    });
    let file = root().join("app/web/tests/layout.json");
    let text = serde_json::to_string_pretty(&found).unwrap() + "\n";
    if std::env::var_os("UPDATE_LAYOUT").is_some() {
        std::fs::write(&file, &text).unwrap();
        return;
    }
    let stored: serde_json::Value = std::fs::read_to_string(&file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    assert_eq!(
        stored,
        found,
        "the window's layout moved: the browser test would click the wrong places. Check the change, then \
         rewrite {} with UPDATE_LAYOUT=1 (it would be:\n{text})",
        file.display()
    );
}
