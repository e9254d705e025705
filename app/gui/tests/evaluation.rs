//! The Evaluation view on real evaluation runs (the shipped full model and
//! the NoTimeAttn ablation on three Double Triangle configurations, each
//! episode archived with its heatmaps and attention maps, as `eval --archive
//! DIR --attention --out DIR/report.json` writes them): the table sorts,
//! the player's last step shows the report's error, A/B pairs the runs as
//! `compare` does; a cut archive shows its completed steps and says so; a
//! folder without a report, another task's archives and two runs of other
//! configurations each give one message, and the window keeps running.
//! Continuing an archived step loads its particles exactly, and the same
//! policy then makes the archived next action. Snapshots of the table with
//! the player, and of A/B.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use foldsformer_gui::Workbench;
use foldsformer_gui::app::Paths;
use foldsformer_gui::browser::{Column, RunPaths};
use foldsformer_lab::EvalCase;
use foldsformer_sim::{ClothShape, Task};

// Only `settle` of the shared helpers.
#[allow(dead_code)]
mod common;
use common::settle;
#[path = "support/dropped.rs"]
mod dropped;
#[path = "support/evaluate.rs"]
mod evaluate;
use dropped::{DroppedBytes, drop_files};

fn evaluate_into(dir: &Path, model: &str, cases: &[EvalCase]) {
    evaluate::evaluate_into(&root(), dir, model, cases);
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A folder under recordings/ (ignored by git), named relative to the
/// repository's root as the window shows it: the same text on every machine.
fn tmp(name: &str) -> PathBuf {
    std::env::set_current_dir(root()).unwrap();
    let dir = PathBuf::from("recordings").join(format!("test-evaluation-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn cases() -> Vec<EvalCase> {
    vec![
        EvalCase { cloth: ClothShape::Square { n: 50 }, rotate_deg: 0.0, seed: 0 },
        EvalCase { cloth: ClothShape::Square { n: 56 }, rotate_deg: 45.0, seed: 1 },
        EvalCase { cloth: ClothShape::Square { n: 44 }, rotate_deg: 200.0, seed: 2 },
    ]
}

fn harness() -> Harness<'static, Workbench> {
    std::env::set_current_dir(root()).unwrap();
    let wb = Workbench::new(Paths { recordings: None, ..Paths::default() }, || {}).unwrap();
    Harness::builder().with_size(egui::vec2(1300.0, 1000.0)).build_ui_state(|ui, wb: &mut Workbench| wb.show(ui), wb)
}

fn snapshot(h: &mut Harness<'static, Workbench>, name: &str) {
    if let Err(e) = h.render() {
        assert!(std::env::var_os("FOLDSFORMER_REQUIRE_SNAPSHOTS").is_none(), "cannot render the window: {e}");
        eprintln!("skipping the {name} snapshot: cannot render ({e})");
        return;
    }
    let options = SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(1_500)
        .output_path(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots"));
    h.snapshot_options(name, &options);
}

fn run(dir: &Path) -> RunPaths {
    RunPaths { dir: dir.to_path_buf(), report: None }
}

#[test]
fn an_evaluation_opens_sorts_plays_and_pairs() {
    let base = tmp("runs");
    let (a, b) = (base.join("full"), base.join("no-time-attn"));
    for (dir, model) in [(&a, "demos/model"), (&b, "demos/ablations/no-time-attn")] {
        std::fs::create_dir_all(dir).unwrap();
        evaluate_into(dir, model, &cases());
    }
    let report: foldsformer_lab::Report =
        serde_json::from_str(&std::fs::read_to_string(a.join("report.json")).unwrap()).unwrap();

    let mut h = harness();
    h.state_mut().open_evaluation(&[run(&a)]);
    h.run();
    let (notes, error) = h.state().browser().status();
    assert!(error.is_none() && notes.is_empty(), "{notes:?} {error:?}");
    // The table sorted by mean error, worst first: the order of the report's figures.
    h.state_mut().browser_mut().sort_by(Column::Mean, true);
    let order = h.state().browser().order();
    let means: Vec<f64> = order.iter().map(|&k| report.configs[k].mean_mm).collect();
    assert!(means.windows(2).all(|w| w[0] >= w[1]), "{means:?}");
    // The worst episode, played: its last step shows the report's error
    // against the demonstrator, read from the archive alone.
    let worst = order[0];
    h.state_mut().browser_mut().select(worst);
    let steps = h.state().browser().episode(0).unwrap().actions.len();
    assert_eq!(steps, Task::DoubleTriangle.steps());
    let errors = h.state().browser().mean_error_mm(0).unwrap().to_vec();
    assert_eq!(errors[0], 0.0, "the flat start is the demonstrator's");
    let last = *errors.last().unwrap();
    assert!((last - report.configs[worst].mean_mm).abs() < 1e-3, "{last} against {}", report.configs[worst].mean_mm);
    let archived = h.state().browser().episode(0).unwrap();
    assert!(archived.heatmaps.iter().all(|m| m[0].is_some() && m[1].is_some()), "heatmaps archived");
    assert!(archived.attention.iter().all(|m| !m.is_empty()), "attention maps archived");
    h.state_mut().browser_mut().set_step(1);
    h.run();
    snapshot(&mut h, "evaluation");

    // A/B: the paired difference is compare's.
    h.state_mut().open_evaluation(&[run(&a), run(&b)]);
    h.run();
    let report_b: foldsformer_lab::Report =
        serde_json::from_str(&std::fs::read_to_string(b.join("report.json")).unwrap()).unwrap();
    let expected = foldsformer_lab::paired(&report, &report_b).unwrap();
    assert_eq!(h.state().browser().pairing(), Some(&expected));
    let order = h.state().browser().order();
    let diffs: Vec<f64> = order.iter().map(|&k| h.state().browser().difference_mm(k).unwrap()).collect();
    assert!(diffs.windows(2).all(|w| w[0] <= w[1]), "sorted by A - B: {diffs:?}");
    h.state_mut().browser_mut().select(order[0]);
    assert!(h.state().browser().episode(1).is_some(), "B's episode of the same configuration");
    h.state_mut().browser_mut().set_step(1);
    h.run();
    snapshot(&mut h, "ab");
}

#[test]
fn bad_folders_give_one_message_each_and_the_window_keeps_running() {
    let base = tmp("bad");
    let good = base.join("good");
    std::fs::create_dir_all(&good).unwrap();
    evaluate_into(&good, "demos/model", &cases()[..2]);
    let mut h = harness();

    // A folder without a report.
    let empty = base.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::copy(good.join("double-triangle-000.mcap"), empty.join("double-triangle-000.mcap")).unwrap();
    h.state_mut().open_evaluation(&[run(&empty)]);
    h.run();
    let (_, error) = h.state().browser().status();
    assert!(error.is_some_and(|e| e.contains("no report of `foldsformer eval` here")), "{error:?}");

    // Another task's archives beside the run's: left out, and said.
    std::fs::copy(good.join("double-triangle-001.mcap"), good.join("all-corners-inward-000.mcap")).unwrap();
    h.state_mut().open_evaluation(&[run(&good)]);
    h.run();
    let (notes, error) = h.state().browser().status();
    assert!(error.is_none(), "{error:?}");
    assert!(notes.len() == 1 && notes[0].contains("all-corners-inward"), "{notes:?}");

    // An archive cut short: its completed steps, and a message that it was cut.
    let bytes = std::fs::read(good.join("double-triangle-001.mcap")).unwrap();
    std::fs::write(good.join("double-triangle-001.mcap"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    h.state_mut().open_evaluation(&[run(&good)]);
    h.state_mut().browser_mut().select(1);
    h.run();
    let episode = h.state().browser().episode(0).expect("the completed steps");
    assert!(episode.truncated.is_some() && episode.actions.len() < Task::DoubleTriangle.steps());
    let (_, error) = h.state().browser().status();
    assert!(error.is_some_and(|e| e.contains("cut short")), "{error:?}");

    // A/B of two runs of other configurations.
    let other = base.join("other");
    std::fs::create_dir_all(&other).unwrap();
    evaluate_into(&other, "demos/model", &cases()[1..]);
    h.state_mut().open_evaluation(&[run(&good), run(&other)]);
    h.run();
    let (_, error) = h.state().browser().status();
    assert!(error.is_some_and(|e| e.starts_with("A/B:") && e.contains("same --configs")), "{error:?}");
    assert!(h.state().browser().pairing().is_none());
    // Still running: the table of A is there.
    assert_eq!(h.state().browser().order().len(), 2);
    h.run();
}

#[test]
fn continuing_from_an_archived_step_loads_its_state_and_makes_the_archived_next_action() {
    let dir = tmp("continue");
    evaluate_into(&dir, "demos/model", &cases()[1..2]);
    let mut h = harness();
    settle(&mut h);
    h.state_mut().open_evaluation(&[run(&dir)]);
    h.state_mut().browser_mut().select(0);
    h.state_mut().browser_mut().set_step(1);
    let archived = h.state().browser().episode(0).unwrap().clone();
    let request = h.state().browser().continue_from(0).expect("a state to continue from");
    assert_eq!(request.checkpoint.as_deref(), Some(Path::new("demos/model")), "the archive's checkpoint");
    h.state_mut().continue_from(request);
    settle(&mut h);
    let (message, error) = h.state().status();
    assert!(error.is_none(), "{message}: {error:?}");
    // The state is the archived one, exactly.
    let view = h.state().view().unwrap();
    assert_eq!(view.steps, 1);
    assert_eq!(view.positions, archived.observations[1].positions, "the loaded particles are the archived ones");
    assert_eq!(view.depth_m, archived.observations[1].depth_m, "and so is the view");
    // The same policy from it: the archived next action, and the archived
    // next state (the archive keeps the solver's state at each step, so
    // the branch goes on exactly as the run did).
    h.get_by_label("Step").click();
    settle(&mut h);
    let step = h.state().policy_steps().last().expect("a policy step").clone();
    assert_eq!(step.step, 1);
    let a = &archived.actions[1];
    for (got, want) in [(step.pick_px, a.pick_px), (step.place_px, a.place_px)] {
        assert!((got[0] - want[0]).abs() < 1e-3 && (got[1] - want[1]).abs() < 1e-3, "{got:?} against {want:?}");
    }
    let now = &h.state().view().unwrap().positions;
    let then = &archived.observations[2].positions;
    let mm = now.iter().zip(then).map(|(p, q)| (p - q).norm()).sum::<f32>() / now.len() as f32 * 1000.0;
    eprintln!("the next state is {mm:.4} mm from the archived one");
    assert!(mm < 1.0, "the next state is {mm} mm from the archived one (at most 1 mm)");
    assert_eq!(now, then, "the next state is the archived one, bit for bit");
}

#[test]
fn dropped_files_open_as_an_evaluation_as_in_the_browser() {
    let base = tmp("dropped");
    let (a, b) = (base.join("full"), base.join("no-time-attn"));
    for (dir, model) in [(&a, "demos/model"), (&b, "demos/ablations/no-time-attn")] {
        std::fs::create_dir_all(dir).unwrap();
        evaluate_into(dir, model, &cases()[..2]);
    }
    let mut h = harness();
    // Archives without their report: one message, saying what to drop.
    drop_files(&mut h, &a, |n| n.ends_with(".mcap"));
    let (message, _) = h.state().status();
    assert!(message.contains("hold no report") && message.contains("report.json"), "{message}");
    assert!(h.state().browser().runs().is_empty());
    // The report and the archives: the table, and the player reads the
    // dropped archive (nothing on disk is named).
    drop_files(&mut h, &a, |_| true);
    let (message, error) = h.state().status();
    assert!(error.is_none() && message.starts_with("opened the evaluation"), "{message} {error:?}");
    assert_eq!(h.state().browser().runs(), vec![Path::new("dropped files 2/report.json")]);
    assert_eq!(h.state().browser().order().len(), 2);
    h.state_mut().browser_mut().select(1);
    let from_disk = foldsformer_record::archive::read_archive(&a.join("double-triangle-001.mcap")).unwrap();
    let shown = h.state().browser().episode(0).expect("the dropped archive, read");
    assert_eq!(shown.observations.len(), from_disk.observations.len());
    assert_eq!(shown.observations[2].positions, from_disk.observations[2].positions);
    // The next drop as B: A/B of the two dropped runs.
    h.state_mut().set_drop_as_b(true);
    drop_files(&mut h, &b, |_| true);
    let (message, _) = h.state().status();
    assert!(message.contains(" against "), "{message}");
    let report_a: foldsformer_lab::Report =
        serde_json::from_str(&std::fs::read_to_string(a.join("report.json")).unwrap()).unwrap();
    let report_b: foldsformer_lab::Report =
        serde_json::from_str(&std::fs::read_to_string(b.join("report.json")).unwrap()).unwrap();
    assert_eq!(h.state().browser().pairing(), Some(&foldsformer_lab::paired(&report_a, &report_b).unwrap()));
    // A folder dropped from the desktop opens where it is.
    h.state_mut().set_drop_as_b(false);
    let folder = std::fs::canonicalize(&a).unwrap();
    h.input_mut().dropped_files.push(Arc::new(DroppedBytes { name: folder.clone(), bytes: Vec::new() }));
    h.run();
    assert_eq!(h.state().browser().runs(), vec![folder.join("report.json")]);
}
