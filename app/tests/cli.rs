//! The `foldsformer sim` commands as a user runs them: outputs on success,
//! one clear error and a non-zero exit on bad input.

use std::path::Path;
use std::process::Command;

mod common;

fn foldsformer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .env("FOLDSFORMER_RERUN", "off")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn sim_fold_writes_images_and_summary() {
    let out = tmp("fold");
    let o = foldsformer(&[
        "sim",
        "fold",
        "--cloth",
        "square:40",
        "--rotate-deg",
        "30",
        "--action",
        "112,60:112,160",
        "--action",
        "5,5:100,100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let depth = image::open(out.join("depth.png")).unwrap();
    assert_eq!(depth.color(), image::ColorType::L16, "depth is 16-bit");
    let depth = depth.to_luma16();
    assert_eq!(depth.dimensions(), (224, 224));
    // The table reads 0.65 m = 6500 in 0.1 mm units; cloth is nearer.
    assert_eq!(depth.get_pixel(0, 0).0[0], 6500);
    assert!(depth.pixels().any(|p| p.0[0] < 6460));
    let mask = image::open(out.join("mask.png")).unwrap().to_luma8();
    assert!(mask.pixels().any(|p| p.0[0] == 255));
    image::open(out.join("rgb.png")).unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let actions = summary["actions"].as_array().unwrap();
    assert_eq!(actions.len(), 2);
    assert!(actions[0]["grasped"].is_u64(), "the first action grasps the cloth");
    assert!(actions[1]["grasped"].is_null(), "the second picks the empty table corner");
    assert!(actions[0]["wall_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(summary["cloth"]["shape"]["kind"], "square");
}

#[test]
fn garments_fold_too() {
    for cloth in ["tshirt", "shorts", "rect:30x20"] {
        let out = tmp(cloth.replace(':', "_").as_str());
        let o = foldsformer(&[
            "sim",
            "fold",
            "--cloth",
            cloth,
            "--action",
            "112,112:120,100",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{cloth}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(out.join("summary.json").exists());
    }
}

#[test]
fn bad_input_gives_one_clear_error_and_a_non_zero_exit() {
    let out = tmp("bad");
    let out_s = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["sim", "fold", "--cloth", "square:0", "--out", out_s], "at least 2 x 2"),
        (&["sim", "fold", "--cloth", "hexagon", "--out", out_s], "square:N"),
        (&["sim", "fold", "--cloth", "square:-4", "--out", out_s], "square:N"),
        (&["sim", "fold", "--action", "1,2;3,4", "--out", out_s], "PICK_U,PICK_V:PLACE_U,PLACE_V"),
        (&["sim", "fold", "--action", "nan,2:3,4", "--out", out_s], "PICK_U,PICK_V:PLACE_U,PLACE_V"),
        (&["sim", "fold", "--action", "400,2:3,4", "--out", out_s], "outside"),
        (&["sim", "fold", "--rotate-deg", "inf", "--out", out_s], "rotation"),
        (&["sim", "fold", "--rotate-deg", "NaN", "--out", out_s], "rotation"),
        (&["sim", "bench", "--runs", "2"], "at least 5"),
    ];
    for (args, needle) in cases {
        let o = foldsformer(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    assert!(!out.join("summary.json").exists(), "nothing is written when the input is bad");
}

#[test]
fn demo_make_then_eval_writes_a_report_and_a_table_row() {
    let dir = tmp("demo-eval");
    let demo = dir.join("demo");
    let o = foldsformer(&["demo", "make", "--task", "double-triangle", "--out", demo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = foldsformer(&["inspect", demo.join("demo.mcap").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("command = demo") && out.contains("episode: 2 completed steps, 3 observations"), "{out}");
    let configs = dir.join("configs.json");
    std::fs::write(&configs, r#"[{"cloth": {"kind": "square", "n": 30}, "rotate_deg": 0}, {"cloth": {"kind": "square", "n": 28}, "rotate_deg": 30, "seed": 3}]"#).unwrap();
    let report = dir.join("out/report.json");
    let o = foldsformer(&[
        "eval",
        "--task",
        "double-triangle",
        "--policy",
        "oracle",
        "--demo",
        demo.to_str().unwrap(),
        "--configs",
        configs.to_str().unwrap(),
        "--threads",
        "2",
        "--out",
        report.to_str().unwrap(),
        "--archive",
        dir.join("archive").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| oracle | double-triangle | 0.00 +- 0.00 |"), "{stdout}");
    // One archive per configuration, which `inspect` reads.
    for k in 0..2 {
        let a = dir.join(format!("archive/double-triangle-{k:03}.mcap"));
        let o = foldsformer(&["inspect", a.to_str().unwrap()]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success() && out.contains("episode: 2 completed steps, 3 observations"), "{out}");
        assert!(
            out.contains("| /camera/depth | foxglove.RawImage | protobuf | 3 |")
                && out.contains("task = double-triangle"),
            "{out}"
        );
    }
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    for key in ["task", "policy", "mean_mm", "std_mm", "symmetric_mean_mm", "miou", "wrinkle_ratio", "configs"] {
        assert!(r.get(key).is_some(), "report lacks {key}");
    }
    assert_eq!(r["configs"].as_array().unwrap().len(), 2);

    // `compare` reads it back: by rotation, and paired with itself (no difference).
    let r_str = report.to_str().unwrap();
    let o = foldsformer(&["compare", "--report", r_str, "--report", r_str]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("| report | double-triangle | 0.00 +- 0.00 |"), "{out}");
    assert!(out.contains("report: 0 deg: 0.0 (0.0), 30 deg: 0.0 (0.0)"), "{out}");
    assert!(out.contains("Paired, report minus report: +0.00 mm (standard error 0.00) over 2 configurations"), "{out}");
    // `compare --archive` sets the episodes step by step against the
    // expert's: the oracle against itself agrees everywhere.
    let archive = dir.join("archive");
    let a_str = archive.to_str().unwrap();
    let o = foldsformer(&["compare", "--archive", a_str, "--expert", a_str]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for step in 1..=2 {
        assert!(out.contains(&format!("| archive | {step} | 2 | 0.0 / 0.0 | 0.0 / 0.0 | 0 | +0.0 |")), "{out}");
    }
    assert!(out.contains("Out of order in archive: none"), "{out}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for (args, needle) in [
        (vec!["compare", "--archive", a_str, "--expert", empty.to_str().unwrap()], "no .mcap files"),
        (vec!["compare", "--archive", "/nonexistent", "--expert", a_str], "cannot read the folder"),
        (vec!["compare", "--archive", a_str], "--expert"),
    ] {
        let o = foldsformer(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle) && !err.contains("panicked"), "{args:?}: {err}");
    }
    // Another configuration list, or a file that is no report: one clear error.
    let mut other = r.clone();
    other["configs"][1]["case"]["rotate_deg"] = serde_json::json!(45.0);
    let other_path = dir.join("other.json");
    std::fs::write(&other_path, serde_json::to_vec(&other).unwrap()).unwrap();
    let o_str = other_path.to_str().unwrap();
    for (args, needle) in [
        (vec!["compare", "--report", r_str, "--report", o_str], "configuration 1: the reports differ here"),
        (vec!["compare", "--report", r_str, "--report", configs.to_str().unwrap()], "not a report"),
        (vec!["compare", "--report", "/nonexistent.json"], "cannot read"),
    ] {
        let o = foldsformer(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle) && !err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}: nothing printed before the error");
    }
    // `compare --candidate` ranks sets of reports by their error as a
    // fraction of the first's: the report above with its distances set to
    // 4 mm (the reference) and to 3 mm (the candidate, 0.75 of it).
    // A network's reading is the report's `reading` field (the name's suffix only shows it).
    let with_reading = |name: &str, mm: f64, policy: &str| {
        let mut x = r.clone();
        x["policy"] = serde_json::json!(policy);
        if policy.contains("+place-on-cloth") {
            x["reading"] = serde_json::json!({"place": "on-cloth", "views": "one"});
        } else if policy.contains("+views-wide") {
            x["reading"] = serde_json::json!({"place": "anywhere", "views": "wide"});
        }
        x["mean_mm"] = serde_json::json!(mm);
        for c in x["configs"].as_array_mut().unwrap() {
            c["mean_mm"] = serde_json::json!(mm);
        }
        std::fs::write(dir.join(format!("{name}-double-triangle.json")), serde_json::to_vec(&x).unwrap()).unwrap();
        dir.join(name).to_str().unwrap().to_string()
    };
    let with_error = |name: &str, mm: f64| with_reading(name, mm, "oracle");
    let (reference, candidate) = (with_error("ref", 4.0), with_error("cand", 3.0));
    let ranked = |extra: &[&str]| {
        let mut args = vec!["compare", "--candidate", &reference, "--candidate", &candidate];
        args.extend(extra);
        foldsformer(&args)
    };
    let o = ranked(&["--tasks", "double-triangle"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains(&format!("| {candidate} | 3.00 (0.750) | 0.750 |")), "{out}");
    assert!(out.contains(&format!("Lowest mean fraction: {candidate} (0.750)")), "{out}");
    // A task whose report is not there (the four tasks by default), or one candidate alone.
    let o = ranked(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("ref-double-straight.json is not there"), "{err}");
    let o = foldsformer(&["compare", "--candidate", &reference, "--tasks", "double-triangle"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("give at least two") && !err.contains("panicked"), "{err}");
    // Two readings a candidate: given in another order than the reference's, refused.
    let one = with_reading("one", 4.0, "foldsformer:m@0123+place-on-cloth");
    let wide = with_reading("wide", 2.0, "foldsformer:m@0123+views-wide");
    let (c_one, c_wide) = (
        with_reading("c-one", 3.0, "foldsformer:n@4567+place-on-cloth"),
        with_reading("c-wide", 2.0, "foldsformer:n@4567+views-wide"),
    );
    let pair = |a: &str, b: &str| format!("{a},{b}");
    let (r2, good, swapped) = (pair(&one, &wide), pair(&c_one, &c_wide), pair(&c_wide, &c_one));
    let o = foldsformer(&["compare", "--candidate", &r2, "--candidate", &good, "--tasks", "double-triangle"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && out.contains(&format!("| {good} | 3.00 (0.750) | 2.00 (1.000) | 0.875 |")), "{out}");
    let o = foldsformer(&["compare", "--candidate", &r2, "--candidate", &swapped, "--tasks", "double-triangle"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("in the reference's order") && o.stdout.is_empty(), "{err}");
    let o = foldsformer(&["compare", "--candidate", &r2, "--candidate", &c_one, "--tasks", "double-triangle"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("1 prefixes, the reference") && err.contains("has 2"), "{err}");
}

#[test]
fn eval_and_demo_refuse_bad_input_with_one_clear_line() {
    let dir = tmp("eval-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let demo = dir.join("demo");
    assert!(
        foldsformer(&["demo", "make", "--task", "all-corners-inward", "--out", demo.to_str().unwrap()])
            .status
            .success()
    );
    let broken = dir.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("demo.mcap"), "not an archive").unwrap();
    let bad_configs = dir.join("bad.json");
    std::fs::write(&bad_configs, r#"[{"cloth": {"kind": "rect", "nx": 30, "ny": 20}, "rotate_deg": 0}]"#).unwrap();
    let outside = dir.join("outside.json");
    std::fs::write(
        &outside,
        r#"[{"cloth": {"kind": "square", "n": 50}, "rotate_deg": 10}, {"cloth": {"kind": "square", "n": 64}, "rotate_deg": 45}]"#,
    )
    .unwrap();
    let not_a_list = dir.join("not-a-list.json");
    std::fs::write(&not_a_list, r#"{"cloth": 3}"#).unwrap();
    let report = dir.join("report.json");
    let (d, r) = (demo.to_str().unwrap(), report.to_str().unwrap());
    // `eval` of all-corners-inward with the oracle, then the case's own flags.
    let acw = |rest: &[&'static str]| -> Vec<String> {
        let mut v: Vec<String> =
            ["eval", "--task", "all-corners-inward", "--policy", "oracle"].map(String::from).to_vec();
        v.extend(rest.iter().map(|s| s.to_string()));
        v
    };
    let with = |mut v: Vec<String>, flag: &str, value: &Path| {
        v.push(flag.to_string());
        v.push(value.to_string_lossy().to_string());
        v
    };
    let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (owned(&["eval", "--task", "fold-it", "--policy", "oracle", "--demo", d, "--out", r]), "unknown task"),
        (
            with(with(acw(&[]), "--demo", Path::new("/nonexistent/demo")), "--out", &report),
            "no such demonstration folder",
        ),
        (with(with(acw(&[]), "--demo", &broken), "--out", &report), "not an MCAP file"),
        (
            owned(&["eval", "--task", "double-triangle", "--policy", "oracle", "--demo", d, "--out", r]),
            "demonstrates all-corners-inward",
        ),
        (with(with(with(acw(&[]), "--demo", &demo), "--configs", &bad_configs), "--out", &report), "configuration 0"),
        (with(with(with(acw(&[]), "--demo", &demo), "--configs", &not_a_list), "--out", &report), "not a JSON list"),
        (
            with(with(with(acw(&[]), "--demo", &demo), "--configs", &outside), "--out", &report),
            "configuration 1: square:64 rotated by 45 deg does not lie wholly in the camera's view",
        ),
        (
            owned(&["run", "--task", "all-corners-inward", "--cloth", "square:64", "--rotate-deg", "45"]),
            "does not lie wholly in the camera's view",
        ),
        (
            with(with(with(acw(&[]), "--demo", &demo), "--configs", Path::new("/nonexistent.json")), "--out", &report),
            "cannot read",
        ),
        (
            owned(&["eval", "--task", "all-corners-inward", "--policy", "/nonexistent.ckpt", "--demo", d, "--out", r]),
            "no such checkpoint",
        ),
        (with(with(acw(&[]), "--demo", &demo), "--out", Path::new("/proc/report.json")), "--out"),
        (with(with(acw(&["--threads", "0"]), "--demo", &demo), "--out", &report), "--threads"),
        (with(with(acw(&["--place", "on-cloth"]), "--demo", &demo), "--out", &report), "only a network's place"),
        (with(with(acw(&["--views", "tta"]), "--demo", &demo), "--out", &report), "only a network reads"),
        (owned(&["demo", "make", "--task", "double-triangle", "--out", "/proc/demo"]), "demo"),
    ];
    for (args, needle) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = foldsformer(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "{args:?}: one error line: {err}");
    }
    assert!(!report.exists(), "no report is left when the evaluation failed");
    let ckpt = dir.join("model.safetensors");
    std::fs::write(&ckpt, b"x").unwrap();
    let o = foldsformer(&[
        "eval",
        "--task",
        "all-corners-inward",
        "--policy",
        ckpt.to_str().unwrap(),
        "--demo",
        d,
        "--out",
        r,
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no checkpoint.json") && !err.contains("panicked"), "{err}");
}

#[test]
fn bench_model_prints_one_json_line_per_figure() {
    let o = foldsformer(&["bench", "model", "--preset", "cpu", "--batch", "2", "--runs", "5", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<serde_json::Value> =
        String::from_utf8_lossy(&o.stdout).lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect();
    let benches: Vec<&str> = lines.iter().map(|l| l["bench"].as_str().unwrap()).collect();
    assert_eq!(benches, ["forward", "forward_attention", "encode_demo", "forward_step", "train_step"]);
    for l in &lines {
        assert_eq!(l["preset"], "cpu");
        assert_eq!(l["device"], "cpu");
        assert!(l["median_ms"].as_f64().unwrap() > 0.0);
        assert!(l["params"].as_u64().unwrap() > 100_000);
    }
    assert!(lines[4]["samples_per_s"].as_f64().unwrap() > 0.0);
    let bad = foldsformer(&["bench", "model", "--preset", "huge"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("use paper, cpu"));
    let bad = foldsformer(&["bench", "model", "--device", "gpu"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("use cpu, cuda or cuda:N"));
}

/// `bench model --torch`: ours and the PyTorch reference on the same
/// network (the same parameter count), a table of ratios. Needs python3
/// with torch (tests/python/requirements.txt); with
/// FOLDSFORMER_REQUIRE_PYTHON set (.ci/run) it fails instead of skipping.
#[test]
fn bench_model_against_torch_prints_the_ratios() {
    let has_torch = Command::new("python3").args(["-c", "import torch"]).output().is_ok_and(|o| o.status.success());
    if !has_torch {
        assert!(std::env::var_os("FOLDSFORMER_REQUIRE_PYTHON").is_none(), "python3 with torch is required");
        eprintln!("skipped: pip install -r tests/python/requirements.txt to run this check");
        return;
    }
    let o = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .args(["bench", "model", "--preset", "cpu", "--batch", "2", "--runs", "5", "--torch", "1"])
        .current_dir(repo_root())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("cpu preset, 1548930 parameters"), "{out}");
    // The header names the CPU's matrix-product kernels (their sums differ).
    assert!(
        ["AVX2+FMA", "AVX-512", "scalar", "portable"].iter().any(|k| out.contains(&format!("{k} matrix products;"))),
        "{out}"
    );
    for row in ["| cpu forward, batch 1 |", "| cpu training step, batch 2 |"] {
        let line = out.lines().find(|l| l.starts_with(row)).unwrap_or_else(|| panic!("no row {row}: {out}"));
        let ratio: f64 = line.trim_end_matches(" |").rsplit("| ").next().unwrap().parse().unwrap();
        assert!(ratio > 0.0 && ratio.is_finite(), "{line}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .args(["bench", "model", "--torch", "1", "--torch-script", "no/such.py"])
        .current_dir(repo_root())
        .output()
        .unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("no such script"));
}

fn repo_root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `eval --task double-triangle --policy POLICY --configs CONFIGS --archive
/// RUN --out RUN/report.json` (and `extra`), from the repository's root;
/// the report's path.
fn eval_archived(policy: &str, configs: &Path, run: &Path, extra: &[&str]) -> std::path::PathBuf {
    let o = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .current_dir(repo_root())
        .args(["eval", "--task", "double-triangle", "--policy", policy, "--rerun", "off"])
        .args(extra)
        .args(["--configs".as_ref(), configs.as_os_str(), "--archive".as_ref(), run.as_os_str()])
        .args(["--out".as_ref(), run.join("report.json").as_os_str()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run.join("report.json")
}

/// `gui --eval DIR --screenshot FILE` on an evaluation the CLI wrote: a
/// picture of the Evaluation view, written headless (under xvfb-run) once
/// the run is open, and the program exits. Without xvfb-run it skips,
/// unless FOLDSFORMER_REQUIRE_SNAPSHOTS is set (as .ci/run does).
#[test]
fn gui_screenshot_writes_a_picture_of_an_evaluation_and_exits() {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        assert!(std::env::var_os("FOLDSFORMER_REQUIRE_SNAPSHOTS").is_none(), "xvfb-run is not installed");
        eprintln!("skipping: no xvfb-run (apt-get install xvfb xauth)");
        return;
    }
    let dir = tmp("screenshot");
    std::fs::create_dir_all(&dir).unwrap();
    let configs = dir.join("two.json");
    std::fs::write(
        &configs,
        r#"[{"cloth": {"kind": "square", "n": 50}, "rotate_deg": 0}, {"cloth": {"kind": "square", "n": 52}, "rotate_deg": 100}]"#,
    )
    .unwrap();
    let run = dir.join("run");
    let root = repo_root();
    eval_archived("demos/model", &configs, &run, &["--attention"]);
    let shot = dir.join("evaluation.png");
    let runtime = dir.join("xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    let o = Command::new("xvfb-run")
        .current_dir(&root)
        .env("XDG_RUNTIME_DIR", &runtime)
        .args(["-a", "-s", "-screen 0 1400x900x24", env!("CARGO_BIN_EXE_foldsformer"), "gui", "--eval"])
        .args([run.as_os_str(), "--screenshot".as_ref(), shot.as_os_str()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&shot).expect("the screenshot opens as a PNG").to_rgb8();
    assert!(img.width() >= 1000 && img.height() >= 600, "{} x {}", img.width(), img.height());
    // Not a blank window: the view's blue cloth is in it.
    let blue = img.pixels().filter(|p| p[2] > 150 && p[0] < 100).count();
    assert!(blue > 2000, "{blue} blue pixels");
}

/// `compare --report A --report B --rerun save:FILE.rrd`: both runs'
/// episodes of each configuration in one recording a configuration (A/
/// and B/ on one step timeline), a file Rerun's own checker accepts; two
/// runs of other configurations are refused before anything is written.
#[test]
fn compare_streams_two_runs_episodes_side_by_side_to_rerun() {
    let dir = tmp("compare-rerun");
    std::fs::create_dir_all(&dir).unwrap();
    let configs = dir.join("two.json");
    std::fs::write(
        &configs,
        r#"[{"cloth": {"kind": "square", "n": 30}, "rotate_deg": 0}, {"cloth": {"kind": "square", "n": 32}, "rotate_deg": 100}]"#,
    )
    .unwrap();
    let one = dir.join("one.json");
    std::fs::write(&one, r#"[{"cloth": {"kind": "square", "n": 30}, "rotate_deg": 0}]"#).unwrap();
    let eval = |policy: &str, configs: &Path, run: &Path| eval_archived(policy, configs, run, &[]);
    let a = eval("oracle", &configs, &dir.join("a"));
    let b = eval("replay", &configs, &dir.join("b"));
    let rrd = dir.join("pairs.rrd");
    let target = format!("save:{}", rrd.display());
    let o =
        foldsformer(&["compare", "--report", a.to_str().unwrap(), "--report", b.to_str().unwrap(), "--rerun", &target]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("2 configurations streamed"), "{out}");
    assert!(rrd.is_file());
    common::rerun_verifies(&rrd);
    let c = eval("oracle", &one, &dir.join("c"));
    let other = dir.join("other.rrd");
    let target = format!("save:{}", other.display());
    let o =
        foldsformer(&["compare", "--report", a.to_str().unwrap(), "--report", c.to_str().unwrap(), "--rerun", &target]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("configurations") && !err.contains("panicked"), "{err}");
    assert!(!other.exists(), "nothing written");
}
