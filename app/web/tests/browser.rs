//! The browser build, end to end: `trunk build --release` of app/web, then
//! `node tests/browser.mjs` (playwright-core driving Debian's headless
//! Chromium): the page loads, a demonstration authored by clicks is saved
//! (downloaded as MCAP), the shipped demonstration and model are loaded,
//! Step is clicked, and the screenshot shows the pick heatmap; then an
//! evaluation run made here (the shipped model on two Double Triangle
//! configurations, archived as `eval --archive` does) is dropped on the
//! window from disk, and its first episode plays.
//!
//! Needs the wasm32 target, trunk 0.21.14, wasm-bindgen-cli (the lockfile's
//! version), clang (zstd's C code for wasm32), Node.js with
//! `npm install` run in app/web, and /usr/bin/chromium: .ci/run installs
//! them and sets FOLDSFORMER_REQUIRE_WEB. Without them the test skips,
//! unless that variable is set.

use std::path::{Path, PathBuf};
use std::process::Command;

use foldsformer_lab::EvalCase;
use foldsformer_sim::ClothShape;

#[path = "../../gui/tests/support/evaluate.rs"]
mod evaluate;

fn web_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// What is missing to build and drive the page, if anything.
fn missing() -> Vec<String> {
    let says = |cmd: &str, arg: &str, want: &str| {
        Command::new(cmd)
            .arg(arg)
            .output()
            .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains(want))
    };
    let mut out = Vec::new();
    if !says("trunk", "--version", "0.21.14") {
        out.push("trunk 0.21.14 (cargo install trunk --version 0.21.14 --locked)".to_string());
    }
    // The version of the lockfile's wasm-bindgen (Cargo.toml pins it).
    if !says("wasm-bindgen", "--version", "0.2.130") {
        out.push("wasm-bindgen 0.2.130 (cargo install wasm-bindgen-cli --version 0.2.130)".to_string());
    }
    if !says("clang", "--version", "clang") {
        out.push("clang, for zstd's C code in wasm32 (apt-get install clang)".to_string());
    }
    let targets = Command::new("rustup").args(["target", "list", "--installed"]).output();
    if !targets.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("wasm32-unknown-unknown")) {
        out.push("the wasm32 target (rustup target add wasm32-unknown-unknown)".to_string());
    }
    if !says("node", "--version", "v") || !web_dir().join("node_modules/playwright-core").is_dir() {
        out.push("Node.js with playwright-core (npm install in app/web)".to_string());
    }
    if !Path::new("/usr/bin/chromium").exists() && std::env::var_os("CHROMIUM").is_none() {
        out.push("Chromium (apt-get install chromium)".to_string());
    }
    out
}

#[test]
fn the_page_loads_steps_the_shipped_model_and_shows_the_heatmap() {
    let missing = missing();
    if !missing.is_empty() {
        assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_WEB").is_none(),
            "FOLDSFORMER_REQUIRE_WEB is set, but these are missing: {}",
            missing.join("; ")
        );
        eprintln!("skipping the browser test; missing: {}", missing.join("; "));
        return;
    }
    let build = Command::new("trunk").args(["build", "--release"]).current_dir(web_dir()).output().unwrap();
    assert!(
        build.status.success(),
        "trunk build failed:\n{}\n{}",
        String::from_utf8_lossy(&build.stdout),
        String::from_utf8_lossy(&build.stderr)
    );
    let shot = web_dir().join("dist/step.png");
    let _ = std::fs::remove_file(&shot);
    let eval_run = std::env::temp_dir().join(format!("foldsformer-browser-eval-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&eval_run);
    std::fs::create_dir_all(&eval_run).unwrap();
    let cases = [
        EvalCase { cloth: ClothShape::Square { n: 50 }, rotate_deg: 30.0, seed: 0 },
        EvalCase { cloth: ClothShape::Square { n: 56 }, rotate_deg: 200.0, seed: 1 },
    ];
    evaluate::evaluate_into(&web_dir().join("../.."), &eval_run, "demos/model", &cases);
    let run = Command::new("node")
        .arg("tests/browser.mjs")
        .env("SCREENSHOT", &shot)
        .env("EVAL_RUN", &eval_run)
        .current_dir(web_dir())
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&eval_run);
    let said = format!("{}\n{}", String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success(), "the browser test failed:\n{said}");
    assert!(said.contains("browser test passed") && said.contains("policy step 1"), "{said}");
    assert!(said.contains("playing configuration 0: square:50 rotated 30 deg, seed 0 (A 2 steps)"), "{said}");
    assert!(std::fs::metadata(&shot).is_ok_and(|m| m.len() > 10_000), "no screenshot at {}", shot.display());
}
