//! Image snapshots of the window (egui_kittest, rendered offscreen by wgpu
//! on a CPU adapter): the Scene panel with a T-shirt laid out (its view as
//! the depth image), the
//! Demonstration panel after two authored actions, the Policy panel after a step of the shipped model,
//! and its Attention panel with a patch chosen. The PNGs under tests/snapshots/ are the user guide's pictures
//! (docs/WORKBENCH.md); a change beyond the tolerance fails, and
//! `UPDATE_SNAPSHOTS=1` rewrites them.

use std::path::{Path, PathBuf};

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use foldsformer_gui::Workbench;
use foldsformer_gui::app::Paths;

mod common;
use common::{choose, click_view, settle};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn harness() -> Harness<'static, Workbench> {
    // Relative paths, as a user starting from the repository's root sees
    // them (and the same text on every machine).
    std::env::set_current_dir(root()).unwrap();
    let paths = Paths { recordings: None, ..Paths::default() };
    let wb = Workbench::new(paths, || {}).unwrap();
    Harness::builder().with_size(egui::vec2(1300.0, 900.0)).build_ui_state(|ui, wb: &mut Workbench| wb.show(ui), wb)
}

/// Per-pixel colour tolerance, and how many pixels may differ (a line of
/// new text is a few thousand): font
/// rasterisation varies a little between renderers.
fn options() -> SnapshotOptions {
    SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(1_500)
        .output_path(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots"))
}

/// Takes a snapshot; without a wgpu adapter (no Mesa lavapipe or llvmpipe:
/// `apt-get install mesa-vulkan-drivers`) it skips, unless
/// FOLDSFORMER_REQUIRE_SNAPSHOTS is set (as .ci/run does once it installed them).
fn snapshot(h: &mut Harness<'static, Workbench>, name: &str) {
    if let Err(e) = h.render() {
        assert!(std::env::var_os("FOLDSFORMER_REQUIRE_SNAPSHOTS").is_none(), "cannot render the window: {e}");
        eprintln!("skipping the {name} snapshot: cannot render ({e})");
        return;
    }
    h.snapshot_options(name, &options());
}

#[test]
fn snapshots_of_the_panels() {
    let mut h = harness();
    settle(&mut h);
    // Scene: the cloth chooser set to the T-shirt, laid flat.
    choose(&mut h, "cloth", "Tshirt");
    h.get_by_label("Reset").click();
    settle(&mut h);
    // The view as the depth image.
    h.get_by_label("depth").click();
    h.run();
    snapshot(&mut h, "scene");
    h.get_by_label("shaded").click();
    h.run();
    choose(&mut h, "cloth", "Square");
    h.get_by_label("Reset").click();
    settle(&mut h);
    click_view(&mut h, 60.0, 60.0);
    click_view(&mut h, 163.0, 163.0);
    settle(&mut h);
    click_view(&mut h, 163.0, 60.0);
    settle(&mut h);
    snapshot(&mut h, "demonstration");
    h.get_by_label("Reset").click();
    settle(&mut h);
    h.get_by_label("demos/double-triangle").click();
    settle(&mut h);
    h.get_by_label("Load checkpoint").click();
    settle(&mut h);
    h.get_by_label("Step").click();
    settle(&mut h);
    snapshot(&mut h, "policy");
    // The Attention panel below: a taller window shows it whole; choose
    // the patch at column 3, row 2 of the space attention map.
    h.set_size(egui::vec2(1300.0, 1500.0));
    settle(&mut h);
    let map = h.get_by_label("space attention").rect();
    common::click_at(&mut h, map.min + egui::vec2(3.5 / 7.0 * map.width(), 2.5 / 7.0 * map.height()));
    settle(&mut h);
    snapshot(&mut h, "attention");
}
