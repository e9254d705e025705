//! The Capture view opens `foldsformer act`'s archives: a real capture (here
//! a RealSense-like one of the simulator), the network's view of it, its
//! heatmaps and the chosen action; dropped as bytes as the browser drops
//! them, or opened from disk.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use foldsformer_gui::Workbench;
use foldsformer_gui::app::Paths;
use foldsformer_lab::policies::Learned;
use foldsformer_lab::{Capture, CapturePolicy, SensorNoise, Setup};
use foldsformer_record::archive::RunInfo;
use foldsformer_sim::{ClothSpec, Intrinsics, Pinhole, Sim, Task};
use nalgebra::Point3;

// Only the dropped file of the shared helpers.
#[allow(dead_code)]
#[path = "support/dropped.rs"]
mod dropped;
use dropped::DroppedBytes;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `act`'s archive of the shipped model on a Double Triangle capture, and its answer.
fn act_archive(path: &Path) -> foldsformer_lab::CaptureAnswer {
    let setup = Setup::default();
    let sim = Sim::new(setup.sim.clone(), &ClothSpec::square(55).rotated(25.0)).unwrap();
    let k = Intrinsics::realsense_640x480();
    let camera = Pinhole::looking_at(k, Point3::new(-0.1, -0.05, 0.8), Point3::origin()).unwrap();
    let mut shot = camera.render(sim.cloth());
    SensorNoise::default().apply(&mut shot.depth_m, 640);
    let (model, _) = foldsformer_record::checkpoint::load_model(&root().join("demos/model")).unwrap();
    let demo = foldsformer_record::read_demo(&root().join("demos/double-triangle")).unwrap();
    let mut policy = CapturePolicy::new(Learned::new(Arc::new(model), "demos/model"), demo);
    let capture = Capture { intrinsics: k, depth_m: &shot.depth_m, mask: &shot.mask };
    let (answer, view, decision) = policy.act(&capture, 1, None, None, None).unwrap();
    let run = RunInfo {
        command: "act".into(),
        task: Some(Task::DoubleTriangle.name().into()),
        extra: [("step".to_string(), "1".to_string())].into(),
        ..RunInfo::default()
    };
    foldsformer_record::archive::write_act(path, &run, &k, &shot.depth_m, &shot.mask, &view, &decision, &answer)
        .unwrap();
    answer
}

fn harness() -> Harness<'static, Workbench> {
    std::env::set_current_dir(root()).unwrap();
    let wb = Workbench::new(Paths { recordings: None, ..Paths::default() }, || {}).unwrap();
    Harness::builder().with_size(egui::vec2(1300.0, 900.0)).build_ui_state(|ui, wb: &mut Workbench| wb.show(ui), wb)
}

#[test]
fn an_act_archive_dropped_or_opened_shows_the_capture_and_its_decision() {
    let dir = std::env::temp_dir().join(format!("foldsformer-gui-capture-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = dir.join("double-triangle.mcap");
    let answer = act_archive(&path);

    // Dropped as the browser drops it: bytes under a name.
    let mut h = harness();
    let bytes = std::fs::read(&path).unwrap();
    h.input_mut().dropped_files.push(Arc::new(DroppedBytes { name: "double-triangle.mcap".into(), bytes }));
    h.run();
    assert!(h.state().capture_shown());
    let (message, _) = h.state().status();
    assert!(message.starts_with("capture dropped files 1/double-triangle.mcap: double-triangle step 1"), "{message}");
    let shown = h.state().capture().episode().expect("the dropped archive, read");
    let cap = shown.capture.as_ref().unwrap();
    assert_eq!((cap.width_px, cap.height_px), (640, 480));
    assert_eq!(cap.answer["pick"]["capture_px"][0].as_f64(), Some(answer.pick.capture_px[0]));
    // Both pictures are drawn, and the answer is written out.
    h.get_by_label("capture");
    h.get_by_label("network view");
    h.get_by_label_contains("pick: capture px");
    h.get_by_label_contains("table plane: camera 0.8");

    // Opened from disk, as `gui --capture FILE` does; the tabs lead back.
    h.state_mut().show_evaluation(true);
    h.run();
    assert!(!h.state().capture_shown());
    h.state_mut().open_capture(&path);
    h.run();
    assert!(h.state().capture_shown() && h.state().capture().episode().is_some());
    h.get_by_label("Workbench").click();
    h.run();
    assert!(!h.state().capture_shown());

    // An archive that is not act's says so.
    let not_act = dir.join("not-act.mcap");
    std::fs::write(&not_act, b"not an archive").unwrap();
    h.state_mut().open_capture(&not_act);
    h.run();
    let (message, _) = h.state().status();
    assert!(message.starts_with("could not open the capture"), "{message}");
    let _ = std::fs::remove_dir_all(&dir);
}
