//! The workbench driven as a user would: clicks on the view author a
//! demonstration that saves and loads back with the same frames; the
//! Policy panel shows the network's own heatmap and action; a bad file is
//! a message in the window, and nothing made is lost.

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use foldsformer_gui::Workbench;
use foldsformer_gui::app::Paths;

mod common;
use common::{choose, click_at, click_view, settle};
use foldsformer_sim::Task;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-gui-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn harness(paths: Paths) -> Harness<'static, Workbench> {
    let wb = Workbench::new(paths, || {}).unwrap();
    Harness::builder().with_size(egui::vec2(1400.0, 1000.0)).build_ui_state(|ui, wb: &mut Workbench| wb.show(ui), wb)
}

#[test]
fn a_demonstration_authored_by_clicks_saves_and_loads_back_the_same_frames() {
    let dir = tmp("author");
    let mut h = harness(Paths {
        demos: dir.clone(),
        model: root().join("demos/model"),
        recordings: Some(dir.join("recordings")),
    });
    settle(&mut h);
    assert_eq!(h.state().strip().len(), 1, "the flat cloth starts the strip");
    // Double Triangle by hand on the 50 x 50 square: a corner to its
    // opposite, then a corner of the triangle to the one across.
    click_view(&mut h, 60.0, 60.0);
    click_view(&mut h, 163.0, 163.0);
    settle(&mut h);
    click_view(&mut h, 163.0, 60.0);
    click_view(&mut h, 60.0, 163.0);
    settle(&mut h);
    assert_eq!(h.state().strip().len(), 3, "{:?}", h.state().status());
    let seen: Vec<Vec<f32>> = h.state().strip().to_vec();
    assert_ne!(seen[0], seen[1], "the first action moved the cloth");
    h.state_mut().set_demo_target("by-hand", Task::DoubleTriangle);
    h.get_by_label("Save demonstration").click();
    settle(&mut h);
    assert_eq!(h.state().status().1, None, "{:?}", h.state().status());
    assert!(dir.join("by-hand/demo.mcap").exists());
    h.get_by_label("Load demonstration").click();
    settle(&mut h);
    let (task, frames) = h.state().demonstration().cloned().expect("loaded");
    assert_eq!(task, Task::DoubleTriangle);
    assert_eq!(frames, seen, "the saved demonstration's frames are the ones the author saw, bit for bit");
    // Undo takes the last action back.
    h.get_by_label("Undo").click();
    settle(&mut h);
    assert_eq!(h.state().strip(), &seen[..2]);
    // The episode before the undo is archived, whole: its views are the ones seen.
    assert!(h.state().recording().contains("episode-002.mcap"), "{}", h.state().recording());
    let run = std::fs::read_dir(dir.join("recordings")).unwrap().flatten().next().expect("a run folder").path();
    let a = foldsformer_record::archive::read_archive(&run.join("episode-001.mcap")).unwrap();
    assert_eq!(a.truncated, None);
    assert_eq!(a.actions.len(), 2);
    let depths: Vec<Vec<f32>> = a.observations.into_iter().map(|o| o.depth_m).collect();
    assert_eq!(depths, seen, "the archive holds the views the author saw");
    assert_eq!(a.run.command, "gui");
}

/// The window with the shipped Double Triangle demonstration and model loaded.
fn with_demo_and_model() -> Harness<'static, Workbench> {
    let mut h = harness(Paths { demos: root().join("demos"), model: root().join("demos/model"), recordings: None });
    settle(&mut h);
    h.get_by_label("demos/double-triangle").click();
    settle(&mut h);
    h.get_by_label("Load checkpoint").click();
    settle(&mut h);
    h
}

#[test]
fn the_policy_panel_shows_the_networks_own_heatmap_and_action() {
    let mut h = with_demo_and_model();
    assert_eq!(h.state().status().1, None, "{:?}", h.state().status());
    let before = h.state().view().cloned().unwrap();
    h.get_by_label("Step").click();
    settle(&mut h);
    let steps = h.state().policy_steps().to_vec();
    assert_eq!(steps.len(), 1, "{:?}", h.state().status());
    let s = &steps[0];
    assert_eq!(s.observation.depth_m, before.depth_m, "it decided from the view shown before the step");
    // The same network on the same input, outside the workbench.
    let (model, _) = foldsformer_record::checkpoint::load_model(&root().join("demos/model")).unwrap();
    let demo = foldsformer_record::read_demo(&root().join("demos/double-triangle")).unwrap();
    let goals = demo.subgoals().unwrap().to_vec();
    let out = foldsformer_policy::infer(&model, &before.depth_m, &goals, &before.mask, 224, false).unwrap();
    assert_eq!(s.pick_px, out.pick_px, "the chosen pick is the network's");
    assert_eq!(s.place_px, out.place_px, "the chosen place is the network's");
    let shown = s.heatmaps[0].as_ref().expect("a pick heatmap");
    assert_eq!(shown.len(), 224 * 224);
    let argmax = |m: &[f32]| m.iter().enumerate().fold((0, f32::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b }).0;
    let (u, v) = (argmax(shown) % 224, argmax(shown) / 224);
    let d = ((u as f32 - out.pick_px[0]).powi(2) + (v as f32 - out.pick_px[1]).powi(2)).sqrt();
    assert!(d < 12.0, "the heatmap's peak ({u}, {v}) is where the pick went {:?}", out.pick_px);
    assert!(!s.errors_m.is_empty() && s.mean_error_mm.is_finite());
    h.get_by_label("pick heatmap");
    h.get_by_label("particle errors");
    // The Attention panel: clicking the patch at column 2, row 3 of the
    // map over sub-goal 0 shows that patch's cross-attention, a bar per
    // sub-goal frame, and its space attention over the observation.
    let w = s.weights.as_ref().expect("the step's attention weights");
    let g = w.grid as f32;
    let map = h.get_by_label("cross-attention to sub-goal 0").rect();
    click_at(&mut h, map.min + egui::vec2((2.5 / g) * map.width(), (3.5 / g) * map.height()));
    let index = 3 * w.grid + 2;
    let weights = h.state().patch_weights().expect("a patch was chosen");
    // The default block is the last; the default head the mean.
    let last = w.blocks.len() - 1;
    let archived: Vec<f32> =
        s.attention.iter().filter(|m| m.name.starts_with(&format!("block{last}/"))).map(|m| m.values[index]).collect();
    assert_eq!(weights, archived, "the bars are the archived maps at that patch");
    assert_eq!(weights.len(), 5, "one weight per sub-goal frame");
    assert!((weights.iter().sum::<f32>() - 1.0).abs() < 1e-3, "softmax weights: {weights:?}");
    // The network's own capture outside the workbench: cross [1, P, heads, S].
    let cap = foldsformer_policy::infer(&model, &before.depth_m, &goals, &before.mask, 224, true).unwrap();
    let cross = &cap.attention.unwrap()[last];
    let mean = cross.cross.as_ref().unwrap().mean(2).unwrap().squeeze(0).unwrap().to_vec2::<f32>().unwrap();
    for (a, b) in weights.iter().zip(&mean[index]) {
        assert!((a - b).abs() < 1e-5, "bars {weights:?} against the network's {:?}", mean[index]);
    }
    let space = h.state().space_weights().expect("the patch's space attention");
    assert_eq!(space.len(), w.patches());
    assert!((space.iter().sum::<f32>() - 1.0).abs() < 1e-3, "a softmax row over the observation's patches");
    h.get_by_label("space attention");
    // Choosing head 0 and block 0 shows that head's weights.
    choose(&mut h, "head", "head 0");
    choose(&mut h, "block", "block 0");
    let head0 = w.cross_row(0, foldsformer_lab::Head::One(0), index).unwrap();
    assert_eq!(h.state().patch_weights().unwrap(), head0, "block 0, head 0 at the chosen patch");
    assert_ne!(head0, weights, "one head of the first block is not the mean of the last");
    assert_eq!(h.state().space_weights().unwrap(), w.space_row(0, foldsformer_lab::Head::One(0), index).unwrap());
    // Undo takes the step back, and the panel forgets it.
    h.get_by_label("Undo").click();
    settle(&mut h);
    assert!(h.state().policy_steps().is_empty());
    assert_eq!(h.state().view().unwrap().depth_m, before.depth_m, "the cloth is as it was before the step");
    assert!(h.query_by_label("pick heatmap").is_none());
}

#[test]
fn run_makes_the_tasks_steps_with_progress_and_cancel_stops_it() {
    let mut h = with_demo_and_model();
    // Cancel right after Run: the Run stops after the step under way.
    h.get_by_label("Run").click();
    h.run();
    assert!(h.state().session().is_busy(), "the Run is under way");
    h.get_by_label("Run: 0 of 2 steps made"); // the progress bar
    h.get_by_label("Cancel").click();
    settle(&mut h);
    let (message, error) = h.state().status();
    assert_eq!(error, None);
    assert!(message.starts_with("cancelled after"), "{message}");
    assert!(h.state().policy_steps().len() < 2, "cancelled before the task's 2 steps");
    // Run again: it makes the remaining steps of the task, and no more.
    h.get_by_label("Run").click();
    settle(&mut h);
    assert_eq!(h.state().status(), ("double-triangle: 2 steps done", None));
    assert_eq!(h.state().policy_steps().len(), 2);
    assert_eq!(h.state().view().unwrap().steps, 2);
}

#[test]
fn a_bad_file_is_a_message_and_nothing_made_is_lost() {
    let dir = tmp("bad");
    std::fs::create_dir_all(dir.join("broken")).unwrap();
    std::fs::write(dir.join("broken/demo.mcap"), b"not an archive").unwrap();
    std::fs::create_dir_all(dir.join("ckpt")).unwrap();
    std::fs::write(dir.join("ckpt/checkpoint.json"), b"{").unwrap();
    let mut h = harness(Paths { demos: dir.clone(), model: dir.join("ckpt"), recordings: None });
    settle(&mut h);
    click_view(&mut h, 60.0, 60.0);
    click_view(&mut h, 112.0, 112.0);
    settle(&mut h);
    let made = h.state().strip().to_vec();
    assert_eq!(made.len(), 2);
    h.state_mut().set_demo_target("broken", Task::DoubleTriangle);
    h.get_by_label("Load demonstration").click();
    settle(&mut h);
    let e = h.state().status().1.map(str::to_string).expect("an error is shown");
    assert!(e.contains("demo.mcap"), "{e}");
    h.get_by_label_contains("not an MCAP file");
    h.get_by_label("Load checkpoint").click();
    settle(&mut h);
    let e = h.state().status().1.map(str::to_string).expect("an error is shown");
    assert!(e.contains("checkpoint.json"), "{e}");
    assert_eq!(h.state().strip(), &made[..], "the authored actions are still there");
    // Saving too early says what is missing.
    h.get_by_label("Save demonstration").click();
    settle(&mut h);
    let e = h.state().status().1.map(str::to_string).expect("an error is shown");
    assert!(e.contains("2 steps but 1 actions"), "{e}");
}
