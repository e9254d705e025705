//! The main job with the shipped files, as a fresh clone has them:
//! `foldsformer run` folds end to end and archives the episode, and the
//! shipped model scores what docs/HISTORY.md#regression-guards says on a
//! fixed subset.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn foldsformer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .env("FOLDSFORMER_RERUN", "off")
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-main-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_main_job_runs_with_the_shipped_model_and_demonstration() {
    let dir = tmp("run");
    let o = foldsformer(&[
        "run",
        "--task",
        "all-corners-inward",
        "--cloth",
        "square:52",
        "--rotate-deg",
        "30",
        "--archive",
        dir.to_str().unwrap(),
        "--rerun",
        &format!("save:{}", dir.join("run.rrd").display()),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The recording opens in Rerun (where its CLI is installed).
    let rrd = dir.join("run.rrd");
    assert!(out.contains(&format!("recording: {}", rrd.display())), "{out}");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 100_000, "the recording holds the episode");
    common::rerun_verifies(&rrd);
    for k in 1..=4 {
        assert!(out.contains(&format!("step {k}: pick")), "{out}");
    }
    assert!(out.contains("mean particle distance to the expert's fold"), "{out}");
    let archive = dir.join("all-corners-inward.mcap");
    let o = foldsformer(&["inspect", archive.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && out.contains("episode: 4 completed steps, 5 observations"), "{out}");
    assert!(out.contains("command = run") && !out.contains("incomplete"), "{out}");
    // The place rule of ours: said in the header, and the fold ends near
    // the expert's (docs/RESULTS.md#limit-place-edge).
    let o = foldsformer(&[
        "run",
        "--task",
        "double-triangle",
        "--cloth",
        "square:52",
        "--rotate-deg",
        "30",
        "--place",
        "on-cloth",
        "--archive",
        "off",
        "--rerun",
        "off",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("place on the cloth (--place on-cloth)") && out.contains("step 2: pick"), "{out}");
    // A missing demonstration: one clear error.
    let o = foldsformer(&["run", "--task", "all-corners-inward", "--demo", "/nonexistent/demo", "--archive", "off"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("/nonexistent/demo") && !err.contains("panicked"), "{err}");
}

/// docs/HISTORY.md#five-seeds: the shipped models on the first 4
/// paper configurations of a task (50 x 50 particles at 0, 30, 45, 60
/// deg). All Corners Inward: the full model, the average of five seeds of
/// stage 5 (1.39, 9.39, 2.26, 11.69 mm), the goal-conditioned ablation,
/// the average of its five seeds (1.47, 8.97, 4.81, 8.92), and the
/// NoTimeAttn ablation, stage 5 (2.18, 13.44, 9.88, 15.12). Double Triangle, the full model: placing
/// anywhere (3.05, 11.12, 47.70, 9.07), on the cloth (4.73, 11.12, 6.86,
/// 5.15) and reading nine views of the observation, `--views wide` (5.07,
/// 9.49, 7.05, 11.93). All Corners Inward, the full model with its place
/// read to a fraction of a pixel: 1.67, 9.69, 1.74, 12.16.
const SUBSET_MEAN_MM: [(&str, &str, &[&str], f64); 7] = [
    ("all-corners-inward", "demos/model", &[], 6.18),
    ("all-corners-inward", "demos/ablations/goal-conditioned", &[], 6.05),
    ("all-corners-inward", "demos/ablations/no-time-attn", &[], 10.16),
    ("double-triangle", "demos/model", &[], 17.73),
    ("double-triangle", "demos/model", &["--place", "on-cloth"], 6.97),
    ("all-corners-inward", "demos/model", &["--place", "anywhere-subpixel"], 6.32),
    ("double-triangle", "demos/model", &["--views", "wide"], 8.39),
];

#[test]
fn the_shipped_models_score_within_ten_percent_of_their_recorded_figures() {
    let dir = tmp("guard");
    let configs = dir.join("subset.json");
    std::fs::write(
        &configs,
        r#"[{"cloth": {"kind": "square", "n": 50}, "rotate_deg": 0, "seed": 0},
            {"cloth": {"kind": "square", "n": 50}, "rotate_deg": 30, "seed": 1},
            {"cloth": {"kind": "square", "n": 50}, "rotate_deg": 45, "seed": 2},
            {"cloth": {"kind": "square", "n": 50}, "rotate_deg": 60, "seed": 3}]"#,
    )
    .unwrap();
    for (task, policy, decode, recorded) in SUBSET_MEAN_MM {
        let mean = subset_mean(&dir, &configs, task, policy, decode);
        assert!(
            (mean - recorded).abs() <= 0.1 * recorded,
            "{task}, {policy}, {decode:?}: {mean} mm against {recorded} mm"
        );
    }
}

/// The mean over `configs` of `policy` decoded as `decode` says (the
/// paper's rule where it is empty).
fn subset_mean(dir: &Path, configs: &Path, task: &str, policy: &str, decode: &[&str]) -> f64 {
    let report = dir.join(format!("{task}-{}{}.json", policy.replace('/', "-"), decode.join("")));
    let mut args =
        vec!["eval", "--task", task, "--policy", policy, "--configs", configs.to_str().unwrap(), "--archive", "off"];
    args.extend(decode);
    args.extend(["--out", report.to_str().unwrap()]);
    let o = foldsformer(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    r["mean_mm"].as_f64().unwrap()
}

/// docs/RESULTS.md#generalisation: the shipped full model on 8
/// configurations of `--configs pose` (past 90 deg, both size extremes):
/// Double Triangle on squares of 44 at 105 deg, 64 at 90, 60 at 315 and 52
/// at 240 (19.27, 14.78, 10.91, 45.16 mm); Double Straight on rectangles
/// of 44 x 39 at 120 deg, 64 x 55 at 180, 56 x 49 at 285 and 48 x 42 at 210
/// (173.29, 20.27, 242.79, 8.81: rectangles standing near upright fail);
/// read with `--views quarter` the two near upright are turned into the
/// network's window and fold (10.59 and 13.07 mm), the other two are not
/// turned and score the same. Read with `--views canonical` (turned into
/// the paper's rotations and, off its sizes, zoomed to their middle, about
/// the cloth's centroid): Double Triangle 12.04, 6.60, 24.81, 45.16 (the
/// two past 90 deg and off the paper's sizes fold); Double Straight 15.66,
/// 12.02, 32.60, 10.85. The goal-conditioned model read so on All Corners
/// Inward, the squares: 6.76, 2.62, 2.28, 10.48.
#[test]
fn the_shipped_model_off_the_papers_grid_scores_its_recorded_figures() {
    let dir = tmp("guard-pose");
    let rectangles = r#"[{"cloth": {"kind": "rect", "nx": 44, "ny": 39}, "rotate_deg": 120},
                {"cloth": {"kind": "rect", "nx": 64, "ny": 55}, "rotate_deg": 180},
                {"cloth": {"kind": "rect", "nx": 56, "ny": 49}, "rotate_deg": 285},
                {"cloth": {"kind": "rect", "nx": 48, "ny": 42}, "rotate_deg": 210}]"#;
    let squares = r#"[{"cloth": {"kind": "square", "n": 44}, "rotate_deg": 105},
                {"cloth": {"kind": "square", "n": 64}, "rotate_deg": 90},
                {"cloth": {"kind": "square", "n": 60}, "rotate_deg": 315},
                {"cloth": {"kind": "square", "n": 52}, "rotate_deg": 240}]"#;
    let (full, goal) = ("demos/model", "demos/ablations/goal-conditioned");
    let cases: [(&str, &str, &str, &[&str], f64); 6] = [
        ("double-triangle", full, squares, &[], 22.53),
        ("double-triangle", full, squares, &["--views", "canonical"], 22.15),
        ("all-corners-inward", goal, squares, &["--views", "canonical"], 5.53),
        ("double-straight", full, rectangles, &[], 111.29),
        ("double-straight", full, rectangles, &["--views", "quarter"], 13.19),
        ("double-straight", full, rectangles, &["--views", "canonical"], 17.78),
    ];
    for (task, policy, cases, decode, recorded) in cases {
        let configs = dir.join(format!("{task}.json"));
        std::fs::write(&configs, cases).unwrap();
        let mean = subset_mean(&dir, &configs, task, policy, decode);
        assert!(
            (mean - recorded).abs() <= 0.1 * recorded,
            "{task} {policy} {decode:?}: {mean} mm against {recorded} mm"
        );
    }
    // A garment is never moved: a T-shirt turned by 90 deg folds the same either way.
    let configs = dir.join("tshirt.json");
    std::fs::write(&configs, r#"[{"cloth": {"kind": "garment", "garment": "tshirt"}, "rotate_deg": 90}]"#).unwrap();
    let one = subset_mean(&dir, &configs, "tshirt-fold", full, &[]);
    let canonical = subset_mean(&dir, &configs, "tshirt-fold", full, &["--views", "canonical"]);
    assert_eq!(one.to_bits(), canonical.to_bits(), "{one} and {canonical} mm");
}
