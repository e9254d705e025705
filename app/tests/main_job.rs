//! The main job with the shipped files, as a fresh clone has them:
//! `foldsformer run` folds end to end and archives the episode, and the
//! shipped model scores what docs/RESULTS.md says on a fixed subset.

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
    // the expert's (docs/RESULTS.md, "Placing on the cloth").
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

/// docs/RESULTS.md ("More expert data" and "Placing on the cloth"): the
/// shipped models on the first 4 paper configurations of a task (50 x 50
/// particles at 0, 30, 45, 60 deg). All Corners Inward: the full model
/// (2.17, 9.22, 7.68, 11.78 mm) and the goal-conditioned ablation (1.49,
/// 7.49, 2.31, 6.80 mm), and ("NoTimeAttn in the rotation window") the
/// NoTimeAttn ablation (4.15, 12.64, 22.04, 26.74). Double Triangle, the
/// full model: placing anywhere (15.22, 14.00, 48.97, 15.56) and on the
/// cloth (5.26, 14.00, 19.10, 13.72). All Corners Inward, the full model
/// with its place read to a fraction of a pixel ("The place to a fraction
/// of a pixel"): 2.59, 9.39, 2.02, 12.85. Double Triangle, the full model
/// reading nine views of the observation, `--views wide` ("Views of the
/// observation"): 9.77, 13.58, 33.32, 12.82.
const SUBSET_MEAN_MM: [(&str, &str, &[&str], f64); 7] = [
    ("all-corners-inward", "demos/model", &[], 7.71),
    ("all-corners-inward", "demos/ablations/goal-conditioned", &[], 4.52),
    ("all-corners-inward", "demos/ablations/no-time-attn", &[], 16.39),
    ("double-triangle", "demos/model", &[], 23.44),
    ("double-triangle", "demos/model", &["--place", "on-cloth"], 13.02),
    ("all-corners-inward", "demos/model", &["--place", "anywhere-subpixel"], 6.71),
    ("double-triangle", "demos/model", &["--views", "wide"], 17.37),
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
