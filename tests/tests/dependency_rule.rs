//! The one-way dependency rule of docs/ARCHITECTURE.md, read from
//! `cargo metadata`: core crates know no UI or CLI crates; the simulator
//! knows no ML or recording crates; the lab crate reads and writes no files
//! (that is the record crate's work); the app depends on core, never the
//! other way.

use std::process::Command;

#[test]
fn core_crates_depend_on_no_ui_cli_or_io_crate() {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let forbidden_in_core = ["egui", "eframe", "egui_kittest", "clap", "indicatif", "anyhow", "foldsformer"];
    let forbidden_in_sim = [
        "candle-core",
        "candle-nn",
        "rerun",
        "mcap",
        "foxglove",
        "foldsformer-policy",
        "foldsformer-record",
        "foldsformer-lab",
    ];
    let mut core_seen = 0;
    for pkg in meta["packages"].as_array().unwrap() {
        let name = pkg["name"].as_str().unwrap();
        let manifest = pkg["manifest_path"].as_str().unwrap().replace('\\', "/");
        let deps: Vec<&str> = pkg["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["kind"].is_null()) // normal dependencies, not dev or build
            .map(|d| d["name"].as_str().unwrap())
            .collect();
        if manifest.contains("/core/") {
            core_seen += 1;
            for bad in forbidden_in_core {
                assert!(!deps.contains(&bad), "core crate {name} depends on {bad}");
            }
        }
        if name == "foldsformer-sim" {
            for bad in forbidden_in_sim {
                assert!(!deps.contains(&bad), "the simulator depends on {bad}");
            }
        }
        if name == "foldsformer-policy" {
            for bad in ["foldsformer-sim", "foldsformer-lab", "foldsformer-record"] {
                assert!(!deps.contains(&bad), "the network sees tensors, not the simulator: it depends on {bad}");
            }
        }
        if name == "foldsformer-lab" {
            for bad in ["foldsformer-record", "image", "serde_json", "mcap", "rerun"] {
                assert!(!deps.contains(&bad), "the lab crate (no files) depends on {bad}");
            }
        }
    }
    assert!(core_seen >= 5, "found the core crates");
    // Rerun (a large stack) is the stream crate's alone among the core crates.
    for pkg in meta["packages"].as_array().unwrap() {
        let name = pkg["name"].as_str().unwrap();
        let uses_rerun = pkg["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["kind"].is_null() && d["name"].as_str() == Some("rerun"));
        if uses_rerun {
            assert!(
                ["foldsformer-stream", "foldsformer-tests"].contains(&name),
                "{name} depends on rerun: streaming belongs in core/stream"
            );
        }
    }
}
