//! `foldsformer datagen`: the same seed gives the same bytes whatever the
//! thread count or sharding, and a run killed with SIGKILL and run again
//! ends with the same dataset as an uninterrupted one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_foldsformer"));
    c.env("FOLDSFORMER_RERUN", "off");
    c
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-datagen-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Every file of a folder and its bytes (manifests included).
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().to_string(), std::fs::read(e.path()).unwrap()))
        .collect()
}

fn random_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "datagen",
        "random",
        "--configs",
        "8",
        "--horizon",
        "3",
        "--seed",
        "11",
        "--min-side",
        "14",
        "--max-side",
        "20",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(out.to_string_lossy().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

#[test]
fn same_seed_same_bytes_whatever_the_threads_and_shards() {
    let (one, two, sharded) = (tmp("one"), tmp("two"), tmp("sharded"));
    assert!(bin().args(random_args(&one, &["--threads", "1"])).status().unwrap().success());
    assert!(bin().args(random_args(&two, &["--threads", "2"])).status().unwrap().success());
    assert_eq!(contents(&one), contents(&two));
    for shard in ["0/3", "1/3", "2/3"] {
        assert!(bin().args(random_args(&sharded, &["--shard", shard])).status().unwrap().success());
    }
    let (a, b) = (contents(&one), contents(&sharded));
    let episodes = |m: &BTreeMap<String, Vec<u8>>| {
        m.iter().filter(|(k, _)| k.ends_with(".mcap")).map(|(k, v)| (k.clone(), v.clone())).collect::<Vec<_>>()
    };
    assert_eq!(episodes(&a), episodes(&b), "shards put together are the whole dataset");
    assert_eq!(episodes(&a).len(), 8);
    // The files read back: 3 actions, 4 observations, exact positions.
    let ep = foldsformer_record::dataset::read_episode(&one.join("episode-000003.mcap")).unwrap();
    assert_eq!(ep.header.actions.len(), 3);
    assert_eq!(ep.depth_m.len(), 4);
    assert_eq!(ep.positions[0].len(), ep.header.particles);
    let listed = foldsformer_record::dataset::dataset_episodes(&sharded).unwrap();
    assert_eq!(listed.len(), 8);
}

#[test]
fn a_killed_run_resumed_equals_an_uninterrupted_run() {
    let (whole, killed) = (tmp("whole"), tmp("killed"));
    let args = |out: &Path| {
        let mut a: Vec<String> = [
            "datagen",
            "expert",
            "--task",
            "all-corners-inward",
            "--episodes",
            "6",
            "--seed",
            "3",
            "--min-side",
            "20",
            "--max-side",
            "26",
            "--threads",
            "1",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.push(out.to_string_lossy().to_string());
        a
    };
    assert!(bin().args(args(&whole)).status().unwrap().success());
    let mut child = bin().args(args(&killed)).stderr(std::process::Stdio::null()).spawn().unwrap();
    let started = Instant::now();
    loop {
        let made = std::fs::read_dir(&killed)
            .map(|d| d.flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".mcap")).count())
            .unwrap_or(0);
        if made >= 2 || started.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let partial = contents(&killed);
    assert!(!partial.keys().any(|k| k.starts_with("manifest")), "no manifest: the run is visibly unfinished");
    assert!(bin().args(args(&killed)).status().unwrap().success());
    let mut resumed = contents(&killed);
    resumed.retain(|k, _| !k.ends_with(".tmp") && !k.ends_with(".part"));
    assert_eq!(contents(&whole), resumed);
}

#[test]
fn bad_datagen_input_is_refused() {
    let out = tmp("bad");
    let o = |args: &[&str]| bin().args(args).output().unwrap();
    let out_s = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["datagen", "random", "--shard", "3/3", "--out", out_s], "--shard"),
        (vec!["datagen", "random", "--shard", "x", "--out", out_s], "--shard"),
        (vec!["datagen", "random", "--corner-bias", "1.5", "--out", out_s], "--corner-bias"),
        (vec!["datagen", "random", "--min-side", "40", "--max-side", "30", "--out", out_s], "--min-side"),
        (vec!["datagen", "expert", "--task", "nope", "--out", out_s], "unknown task"),
        (vec!["datagen", "random", "--rotate-deg", "75,-15", "--out", out_s], "--rotate-deg"),
        (vec!["datagen", "random", "--rotate-deg", "0", "--out", out_s], "--rotate-deg"),
        (vec!["datagen", "random", "--rotate-deg", "-200,200", "--out", out_s], "--rotate-deg"),
        (vec!["datagen", "random", "--rotate-deg", "nan,3", "--out", out_s], "--rotate-deg"),
        (vec!["datagen", "random", "--configs", "1", "--out", "/proc/dataset"], "/proc/dataset"),
    ] {
        let r = o(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn the_rotation_window_is_the_one_asked_for_and_the_default_manifest_is_unchanged() {
    let (paper, window) = (tmp("paper-window"), tmp("window"));
    let expert = |out: &Path, extra: &[&str]| {
        let mut a: Vec<String> = ["datagen", "expert", "--task", "double-triangle", "--episodes", "6", "--seed", "5"]
            .iter()
            .chain(["--min-side", "14", "--max-side", "18", "--out"].iter())
            .map(|s| s.to_string())
            .collect();
        a.push(out.to_string_lossy().to_string());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    assert!(bin().args(expert(&paper, &[])).status().unwrap().success());
    assert!(bin().args(expert(&window, &["--rotate-deg", "50.3,80.7"])).status().unwrap().success());
    let rotations = |dir: &Path| -> Vec<f32> {
        foldsformer_record::dataset::dataset_episodes(dir)
            .unwrap()
            .iter()
            .map(|p| foldsformer_record::dataset::read_episode(p).unwrap().header.cloth.rotate_deg)
            .collect()
    };
    let (a, b) = (rotations(&paper), rotations(&window));
    assert_eq!(b.len(), 6);
    assert!(a.iter().all(|r| (-45.0..45.0).contains(r)), "{a:?}");
    assert!(b.iter().all(|r| (50.3..80.7).contains(r)), "{b:?}");
    // The paper's window writes the manifest as before the option existed
    // (old datasets still resume); another window is recorded in it.
    let manifest = |dir: &Path| std::fs::read_to_string(dir.join("manifest-shard-0-of-1.json")).unwrap();
    assert!(!manifest(&paper).contains("rotate_deg"));
    assert!(manifest(&window).contains("rotate_deg"));
    // A rerun with the same window resumes (nothing left to make); one
    // with another window is another run.
    let o = bin().args(expert(&window, &["--rotate-deg", "50.3,80.7"])).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin().args(expert(&window, &["--rotate-deg", "-45,45"])).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("another run"));
}

#[test]
fn a_rerun_with_other_settings_into_the_same_folder_is_refused() {
    let out = tmp("mixed");
    assert!(bin().args(random_args(&out, &[])).status().unwrap().success());
    let mut args = random_args(&out, &[]);
    let seed = args.iter().position(|a| a == "--seed").unwrap() + 1;
    args[seed] = "12".into();
    let o = bin().args(&args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "mixing two runs must fail");
    assert!(err.contains("another run"), "{err}");
}

/// `datagen on-policy`: the shipped model folds the cloths of `datagen
/// expert`'s episodes (same seed, window and sizes); every observation is
/// labelled with the demonstrator's action from it, and training reads the
/// episodes as borrowing an expert episode's sub-goal frames.
#[test]
fn on_policy_data_is_the_policys_states_with_the_experts_labels() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (on, expert) = (tmp("on-policy"), tmp("on-policy-expert"));
    let args = |kind: &str, out: &Path, extra: &[&str]| {
        let mut a: Vec<String> = ["datagen", kind, "--task", "double-triangle", "--episodes", "3", "--seed", "5"]
            .iter()
            .chain(["--min-side", "14", "--max-side", "18", "--rotate-deg", "-15,75", "--out"].iter())
            .map(|s| s.to_string())
            .collect();
        a.push(out.to_string_lossy().to_string());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |a: Vec<String>| bin().current_dir(&root).args(a).output().unwrap();
    let o = run(args("on-policy", &on, &["--policy", "demos/model"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(run(args("expert", &expert, &[])).status.success());

    let manifest = std::fs::read_to_string(on.join("manifest-shard-0-of-1.json")).unwrap();
    assert!(
        manifest.contains("\"kind\": \"on-policy\"") && manifest.contains("foldsformer:demos/model@"),
        "{manifest}"
    );
    let read = |dir: &Path, k: u64| {
        foldsformer_record::dataset::read_episode(&dir.join(foldsformer_record::dataset::episode_name(k))).unwrap()
    };
    let mut moved_apart = 0;
    for k in 0..3 {
        let (a, b) = (read(&on, k), read(&expert, k));
        assert_eq!(a.header.kind, "on-policy");
        assert_eq!(a.header.cloth, b.header.cloth, "episode {k}: the expert episode's cloth");
        assert_eq!(a.positions[0], b.positions[0]);
        assert_eq!(a.header.actions.len(), 2);
        // From the same flat start the label is the expert's first action.
        assert_eq!(a.header.actions[0].action, b.header.actions[0].action, "episode {k}");
        if a.positions[1] != b.positions[1] {
            moved_apart += 1;
        }
    }
    assert!(moved_apart > 0, "the model folded every small cloth exactly as the expert: these are not its own states");

    let set = foldsformer_record::training_data::load_training_set(&[&on, &expert], 28, &|_, _| {}).unwrap();
    let borrowed = set
        .trajectories
        .iter()
        .filter(|t| matches!(t.subgoals, foldsformer_policy::train::Subgoals::Borrowed { .. }))
        .count();
    assert_eq!(borrowed, 3);

    // Resuming with another policy is another run; bad policies and
    // demonstrations are refused by name.
    let o = run(args("on-policy", &on, &["--policy", "oracle"]));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("another run"));
    let bad = tmp("on-policy-bad");
    for (extra, needle) in [
        (vec!["--policy", "no-such-run"], "--policy"),
        (vec!["--policy", "oracle", "--demo", "demos/all-corners-inward"], "demonstrates"),
        (vec!["--policy", "oracle", "--place", "on-cloth"], "--place"),
    ] {
        let o = run(args("on-policy", &bad, &extra));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?}");
        assert!(err.contains(needle) && !err.contains("panicked"), "{extra:?}: {err}");
    }
    assert!(!bad.join("manifest-shard-0-of-1.json").exists());
}
