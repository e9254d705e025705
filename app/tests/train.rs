//! `foldsformer train` end to end on a tiny dataset: the run folder, a
//! resume that continues exactly, Ctrl-C leaving a checkpoint that resumes,
//! refusals, `eval --policy RUN` using the checkpoint, and `average`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn foldsformer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_foldsformer")).env("FOLDSFORMER_RERUN", "off").args(args).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A tiny network at 56 px (7 x 7 tokens of 8 px).
fn config(dir: &Path, name: &str, epochs: usize) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "seed = 3\nepochs = {epochs}\nbatch = 4\nthreads = 1\ncheckpoint_every = 2\n\n[model]\npreset = \"cpu\"\n\
             img_px = 56\npatch_px = 8\ndim = 16\nheads = 2\nblocks = 1\nmlp_hidden = 32\ndecoder_channels = [8, 8, 8]\n\n\
             [data]\nval_fraction = 0.25\n"
        ),
    )
    .unwrap();
    p
}

/// 4 random trajectories of 4 actions on small cloths: 4 samples each.
fn dataset(dir: &Path) -> PathBuf {
    let data = dir.join("data");
    let o = foldsformer(&[
        "datagen",
        "random",
        "--configs",
        "4",
        "--horizon",
        "4",
        "--seed",
        "5",
        "--min-side",
        "14",
        "--max-side",
        "18",
        "--out",
        data.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    data
}

fn state(run: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(run.join("checkpoint.json")).unwrap()).unwrap()
}

fn losses(run: &Path) -> Vec<f64> {
    state(run)["history"].as_array().unwrap().iter().map(|r| r["loss"].as_f64().unwrap()).collect()
}

fn train(cfg: &Path, data: &Path, run: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "train",
        "--config",
        cfg.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    foldsformer(&args)
}

#[test]
fn train_resume_interrupt_and_evaluate() {
    let dir = tmp("all");
    let data = dataset(&dir);
    let (two, one) = (config(&dir, "two.toml", 2), config(&dir, "one.toml", 1));

    // Two epochs straight through: 3 training trajectories x 4 samples / batch 4 = 3 steps an epoch.
    let whole = dir.join("whole");
    let o = train(&two, &data, &whole, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = state(&whole);
    assert_eq!((s["step"].as_u64(), s["complete"].as_bool()), (Some(6), Some(true)));
    assert!(whole.join("train.toml").exists() && whole.join("step-00000006.weights.safetensors").exists());
    assert_eq!(s["epochs"].as_array().unwrap().len(), 2);
    assert!(s["epochs"][1]["val_loss"].as_f64().is_some(), "validation loss each epoch");

    // One epoch, then --resume with two: the same losses and weights.
    let resumed = dir.join("resumed");
    assert!(train(&one, &data, &resumed, &[]).status.success());
    let o = train(&two, &data, &resumed, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(losses(&resumed), losses(&whole), "a resumed run continues exactly");
    assert_eq!(
        std::fs::read(resumed.join("step-00000006.weights.safetensors")).unwrap(),
        std::fs::read(whole.join("step-00000006.weights.safetensors")).unwrap()
    );

    // Refusals: an existing run without --resume, --resume of nothing, other data.
    let o = train(&two, &data, &whole, &[]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--resume"));
    let o = train(&two, &data, &dir.join("nothing"), &["--resume"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("holds no checkpoint"));
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "epochs = 2\nlearning_rate = 3\n").unwrap();
    let o = train(&bad, &data, &dir.join("bad"), &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bad.toml") && err.contains("learning_rate"), "{err}");
    if !cfg!(feature = "cuda") {
        // A GPU asked of a build without CUDA: told how to get one, before any data is read.
        let o = train(&two, &data, &dir.join("gpu"), &["--device", "cuda"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("--features cuda") && !dir.join("gpu").exists(), "{err}");
    }

    // Ctrl-C: a checkpoint that --resume finishes.
    let long = config(&dir, "long.toml", 400);
    let run = dir.join("interrupted");
    let mut child = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .env("FOLDSFORMER_RERUN", "off")
        .args([
            "train",
            "--config",
            long.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
        ])
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !(run.join("checkpoint.json").exists() && state(&run)["step"].as_u64().unwrap_or(0) >= 2) {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint after 2 minutes");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "an interrupted run exits 130");
    let s = state(&run);
    assert_eq!(s["complete"].as_bool(), Some(false));
    let stopped_at = s["step"].as_u64().unwrap();
    assert!(stopped_at < 1200, "it stopped early");
    // Epochs may change on --resume: two epochs end the interrupted run.
    let o = train(&two, &data, &run, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = state(&run);
    assert_eq!(s["complete"].as_bool(), Some(true));
    assert!(s["step"].as_u64().unwrap() >= stopped_at);

    // eval --policy with the run folder: the checkpoint's network folds the cloth.
    let configs = dir.join("configs.json");
    std::fs::write(&configs, r#"[{"cloth": {"kind": "square", "n": 30}, "rotate_deg": 10}]"#).unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../demos/double-triangle");
    let report = dir.join("report.json");
    let eval = |policy: &Path| {
        foldsformer(&[
            "eval",
            "--task",
            "double-triangle",
            "--policy",
            policy.to_str().unwrap(),
            "--demo",
            demo.to_str().unwrap(),
            "--configs",
            configs.to_str().unwrap(),
            "--out",
            report.to_str().unwrap(),
            "--archive",
            "off",
        ])
    };
    let o = eval(&whole);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert!(r["policy"].as_str().unwrap().starts_with("foldsformer:"), "{}", r["policy"]);
    assert!(r["mean_mm"].as_f64().unwrap().is_finite());

    // The main job with this checkpoint: each step printed, the final distance, an archive.
    let arch = dir.join("run-archive");
    let o = foldsformer(&[
        "run",
        "--task",
        "double-triangle",
        "--cloth",
        "square:30",
        "--rotate-deg",
        "20",
        "--checkpoint",
        whole.to_str().unwrap(),
        "--demo",
        demo.to_str().unwrap(),
        "--archive",
        arch.to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.contains("step 1: pick") && out.contains("step 2: pick") && out.contains("mean particle distance"),
        "{out}"
    );
    let a = arch.join("double-triangle.mcap");
    let o = foldsformer(&["inspect", a.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("| /policy/pick_heatmap | foxglove.RawImage | protobuf | 2 |"));
    // A demonstration of another task, a missing checkpoint: one clear error each.
    let other = Path::new(env!("CARGO_MANIFEST_DIR")).join("../demos/all-corners-inward");
    for (args, needle) in [
        (
            vec!["--checkpoint", whole.to_str().unwrap(), "--demo", other.to_str().unwrap()],
            "demonstrates all-corners-inward",
        ),
        (vec!["--checkpoint", "/nonexistent/run"], "no checkpoint.json"),
    ] {
        let mut full = vec!["run", "--task", "double-triangle", "--archive", "off"];
        full.extend(args);
        let o = foldsformer(&full);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle) && !err.contains("panicked"), "{err}");
    }

    // `average`: `whole` and a run of another seed share the network;
    // their mean is a checkpoint that `eval` reads, that records its
    // sources, and that refuses --resume and `plot loss`. Refusals: one
    // checkpoint, shares that do not match, an existing folder, another network.
    let seed_cfg = dir.join("seed4.toml");
    std::fs::write(&seed_cfg, std::fs::read_to_string(&one).unwrap().replace("seed = 3", "seed = 4")).unwrap();
    let seed4 = dir.join("seed4");
    assert!(train(&seed_cfg, &data, &seed4, &[]).status.success());
    let soup = dir.join("soup");
    let (w, r, soup_s) = (whole.to_str().unwrap(), seed4.to_str().unwrap(), soup.to_str().unwrap());
    let o = foldsformer(&["average", "--checkpoint", w, "--checkpoint", r, "--shares", "3,1", "--out", soup_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = state(&soup);
    let from = s["averaged_from"].as_array().unwrap();
    assert_eq!(from.len(), 2);
    assert_eq!((from[0]["share"].as_f64(), from[1]["share"].as_f64()), (Some(0.75), Some(0.25)));
    assert_eq!(from[0]["weights_digest"], state(&whole)["weights_digest"]);
    let digest = s["weights_digest"].as_str().unwrap().to_string();
    assert!(digest != from[0]["weights_digest"] && digest != from[1]["weights_digest"], "new weights");
    // Every weight is 3/4 of `whole`'s and 1/4 of the other seed's.
    let weights = |p: &Path| foldsformer_record::checkpoint::read_checkpoint(p).unwrap().weights;
    let (wa, wb, ws) = (weights(&whole), weights(&seed4), weights(&soup));
    let mut differing = 0;
    for (name, t) in &ws {
        let v = |t: &candle_core::Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let (a, b, m) = (v(&wa[name]), v(&wb[name]), v(t));
        for ((x, y), z) in a.iter().zip(&b).zip(&m) {
            assert!((z - (0.75 * x + 0.25 * y)).abs() <= 1e-5 * (1.0 + x.abs() + y.abs()), "{name}");
        }
        differing += usize::from(a != b);
    }
    assert!(ws.len() == wa.len() && differing > 0);
    let o = eval(&soup);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r2: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert!(r2["policy"].as_str().unwrap().ends_with(&digest), "{}", r2["policy"]);
    let png = dir.join("loss.png");
    let o = foldsformer(&["plot", "loss", "--run", soup_s, "--out", png.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("plot the runs averaged") && !png.exists(), "{err}");
    let o = train(&two, &data, &soup, &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--init") && !err.contains("panicked"), "{err}");
    let one_cfg = dir.join("narrow.toml");
    std::fs::write(&one_cfg, std::fs::read_to_string(&one).unwrap().replace("dim = 16", "dim = 8")).unwrap();
    let narrow = dir.join("narrow");
    assert!(train(&one_cfg, &data, &narrow, &[]).status.success());
    let n = narrow.to_str().unwrap();
    let other = dir.join("soup2");
    let o2 = other.to_str().unwrap();
    let kept = std::fs::read(soup.join("checkpoint.json")).unwrap();
    let missing = dir.join("no-such-run");
    let m = missing.to_str().unwrap();
    for (args, needle) in [
        (vec!["--checkpoint", w, "--out", o2], "at least two"),
        (vec!["--checkpoint", w, "--checkpoint", m, "--out", o2], "no-such-run: no checkpoint.json here"),
        (vec!["--checkpoint", w, "--checkpoint", r, "--out", r], "is also a --checkpoint"),
        (vec!["--checkpoint", w, "--checkpoint", w, "--out", o2], "given twice"),
        (vec!["--checkpoint", w, "--checkpoint", r, "--shares", "1,nan", "--out", o2], "--shares: NaN"),
        (vec!["--checkpoint", w, "--checkpoint", r, "--shares", "1e308,1e308", "--out", o2], "sum to inf"),
        (vec!["--checkpoint", w, "--checkpoint", r, "--shares", "1", "--out", o2], "2 checkpoints"),
        (vec!["--checkpoint", w, "--checkpoint", r, "--shares", "1,0", "--out", o2], "above 0"),
        (vec!["--checkpoint", w, "--checkpoint", r, "--out", soup_s], "already holds a checkpoint"),
        (vec!["--checkpoint", w, "--checkpoint", n, "--out", o2], "dim 8 here, 16 there"),
    ] {
        let mut full = vec!["average"];
        full.extend(args);
        let o = foldsformer(&full);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle) && !err.contains("panicked"), "{needle}: {err}");
    }
    assert!(!other.join("checkpoint.json").exists(), "a refused average writes nothing");
    assert_eq!(std::fs::read(soup.join("checkpoint.json")).unwrap(), kept, "nor touches the average already there");

    // A damaged weights file: one clear error naming it.
    std::fs::write(whole.join("step-00000006.weights.safetensors"), b"not safetensors").unwrap();
    let o = eval(&whole);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("step-00000006.weights.safetensors") && !err.contains("panicked"),
        "{err}"
    );
}

/// `train --init` from a run at another input size (the same network
/// otherwise) resamples the position embedding to the new grid and says
/// so; a run of another width is refused with one clear error.
#[test]
fn init_at_another_input_size_resamples_the_position_embedding() {
    let dir = tmp("resize");
    let data = dataset(&dir);
    let small = dir.join("small");
    let o = train(&config(&dir, "one.toml", 1), &data, &small, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // 112 px with the same 8 px patches: 14 x 14 tokens.
    let text = std::fs::read_to_string(config(&dir, "big.toml", 1)).unwrap().replace("img_px = 56", "img_px = 112");
    let big_cfg = dir.join("big.toml");
    std::fs::write(&big_cfg, &text).unwrap();
    let big = dir.join("big");
    let o = train(&big_cfg, &data, &big, &["--init", small.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("resampled from 7 x 7 to 14 x 14"), "{err}");
    let s = state(&big);
    assert_eq!((s["network"]["img_px"].as_u64(), s["complete"].as_bool()), (Some(112), Some(true)));
    assert!(s["init"].as_str().unwrap().contains("small"), "{s}");

    // Wider as well as larger: not the same network.
    let wide_cfg = dir.join("wide.toml");
    std::fs::write(&wide_cfg, text.replace("dim = 16", "dim = 32")).unwrap();
    let o = train(&wide_cfg, &data, &dir.join("wide"), &["--init", small.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("more than its input size"), "{err}");
    assert!(!dir.join("wide").join("checkpoint.json").exists(), "a refused run leaves no checkpoint");
}

#[test]
fn plot_loss_lays_chained_runs_end_to_end_and_refuses_what_is_not_a_run() {
    let dir = tmp("plot-loss");
    let data = dataset(&dir);
    // Two epochs (6 steps), then one more from its weights (3 steps).
    let (first, second) = (dir.join("first"), dir.join("second"));
    assert!(train(&config(&dir, "two.toml", 2), &data, &first, &[]).status.success());
    let o = train(&config(&dir, "one.toml", 1), &data, &second, &["--init", first.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("loss.png");
    let o = foldsformer(&[
        "plot",
        "loss",
        "--run",
        first.to_str().unwrap(),
        "--run",
        second.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("steps 1 to 6") && said.contains("steps 7 to 9"), "{said}");
    let png = image::open(&out).unwrap();
    assert!(png.width() > 100 && png.height() > 100);
    // An average has no losses of its own, an evaluation summary is not a
    // training record, a missing file is missing: one clear error each, no PNG.
    let soup = dir.join("soup");
    let o = foldsformer(&[
        "average",
        "--checkpoint",
        first.to_str().unwrap(),
        "--checkpoint",
        second.to_str().unwrap(),
        "--out",
        soup.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = Path::new(env!("CARGO_MANIFEST_DIR")).join("../demos/model/evaluation.jsonl");
    let bad = dir.join("bad.png");
    for (run, want) in [
        (soup, "plot the runs averaged"),
        (summary, "not a training record"),
        (dir.join("missing.json"), "missing.json: no such file"),
    ] {
        let o = foldsformer(&["plot", "loss", "--run", run.to_str().unwrap(), "--out", bad.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(want) && !err.contains("panicked"), "{err}");
        assert!(!bad.exists());
    }
}
