//! Ctrl-C during `eval`: the command stops after the running episodes'
//! current steps, exits 130, writes no report, and leaves every archive
//! whole (finished, readable) with the steps it completed.

use std::path::Path;
use std::process::Command;

mod common;
use std::time::{Duration, Instant};

#[test]
fn sigint_leaves_valid_archives_of_the_completed_steps() {
    let dir = std::env::temp_dir().join(format!("foldsformer-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../demos/all-corners-inward");
    let archive = dir.join("archive");
    let report = dir.join("report.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .env("FOLDSFORMER_RERUN", "off")
        .args(["eval", "--task", "all-corners-inward", "--policy", "oracle", "--threads", "1", "--demo"])
        .arg(&demo)
        .arg("--out")
        .arg(&report)
        .arg("--archive")
        .arg(&archive)
        .arg("--rerun")
        .arg(format!("save:{}", dir.join("eval.rrd").display()))
        .spawn()
        .unwrap();
    // Wait for the first finished archive, then interrupt the second episode.
    let start = Instant::now();
    let finished = |d: &Path| {
        std::fs::read_dir(d)
            .map_or(0, |r| r.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "mcap")).count())
    };
    while finished(&archive) < 1 {
        assert!(start.elapsed() < Duration::from_secs(120), "no archive after 2 minutes");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert!(!report.exists(), "no report for an interrupted evaluation");
    let files: Vec<_> = std::fs::read_dir(&archive).unwrap().flatten().map(|e| e.path()).collect();
    assert!(files.iter().all(|p| p.extension().is_some_and(|x| x == "mcap")), "no .part file left: {files:?}");
    assert!(files.len() < 40, "it stopped early");
    let mut partial = 0;
    for f in &files {
        let o = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
            .env("FOLDSFORMER_RERUN", "off")
            .arg("inspect")
            .arg(f)
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success() && !out.contains("incomplete"), "{}: {out}", f.display());
        if !out.contains("episode: 4 completed steps") {
            partial += 1;
        }
    }
    assert!(partial <= 1, "only the interrupted episode has fewer steps");
    // The Rerun recording is closed properly too.
    let rrd = dir.join("eval.rrd");
    assert!(rrd.exists(), "the recording is written");
    common::rerun_verifies(&rrd);
}
