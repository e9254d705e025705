//! `foldsformer bench model`: the network's speed on this machine.

use std::time::Instant;

use anyhow::{Context, Result, bail};
use candle_core::{DType, Tensor};
use candle_nn::VarBuilder;
use clap::Subcommand;
use foldsformer_policy::device::synchronize;
use foldsformer_policy::init::{init_varmap, param_count};
use foldsformer_policy::train::OptimizerConfig;
use foldsformer_policy::train::adam::{Adam, bce_with_logits};
use foldsformer_policy::{Foldsformer, FoldsformerConfig, device_name, parse_device};
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Times the forward pass (with and without attention capture) and one
    /// training step (forward, BCE on both heads, backward, Adam).
    Model {
        /// paper, cpu, or a training configuration (TOML) whose [model] to time.
        #[arg(long, default_value = "cpu")]
        preset: String,
        /// Batch size of the training step (the forward passes use 1).
        #[arg(long, default_value_t = 8)]
        batch: usize,
        /// Runs per figure (at least 5).
        #[arg(long, default_value_t = 7)]
        runs: usize,
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
        /// Where to compute: cpu, or cuda / cuda:N in a build with `--features cuda`.
        #[arg(long, default_value = "cpu")]
        device: String,
        /// Also time the repository's PyTorch reference (tests/python/bench_torch.py, which needs
        /// python3 with torch) on the same shapes, batch and thread count, alternating with ours
        /// for this many rounds, and print the ratios (cpu and paper presets, on the CPU).
        #[arg(long, value_name = "ROUNDS")]
        torch: Option<usize>,
        /// The PyTorch side's script.
        #[arg(long, default_value = "tests/python/bench_torch.py")]
        torch_script: std::path::PathBuf,
    },
    /// Times `act` on a synthetic 640 x 480 RealSense capture (`sim capture`'s defaults): the
    /// preprocessing (table plane, reprojection, holes) and the policy, medians of --runs.
    Act {
        /// Runs (at least 5).
        #[arg(long, default_value_t = 21)]
        runs: usize,
        /// The task.
        #[arg(long, default_value = "all-corners-inward")]
        task: foldsformer_sim::Task,
    },
    /// Opens the workbench window (needs a display; `xvfb-run` without one),
    /// times its start to the first frame, and its frame rate while a
    /// pick-and-place animates; then closes it.
    Gui {
        /// Folder of the demonstrations.
        #[arg(long, default_value = "demos")]
        demos: std::path::PathBuf,
        /// Instead: the Evaluation view on this run (`eval --archive DIR`), headless: opening it,
        /// choosing an episode, a step of the slider.
        #[arg(long)]
        eval: Option<std::path::PathBuf>,
    },
}

#[derive(Serialize)]
struct Line<'a> {
    bench: &'a str,
    preset: &'a str,
    device: &'a str,
    batch: usize,
    median_ms: f64,
    params: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    samples_per_s: Option<f64>,
}

pub fn run(command: BenchCommand) -> Result<()> {
    let (preset, batch, runs, json, device) = match command {
        BenchCommand::Model { preset, batch, runs, torch: Some(rounds), torch_script, device, .. } => {
            return side_by_side(&preset, batch, runs, rounds, &torch_script, &device);
        }
        BenchCommand::Model { preset, batch, runs, json, device, .. } => (preset, batch, runs, json, device),
        BenchCommand::Act { runs, task } => return crate::act_cmd::bench(runs, task),
        BenchCommand::Gui { eval: Some(dir), .. } => {
            let runs = [foldsformer_gui::browser::RunPaths { dir, report: None }];
            let r = foldsformer_gui::bench::bench_browser(&runs).map_err(anyhow::Error::msg)?;
            say!(
                "gui --eval: {} episodes; opening {:.1} ms, choosing an episode {:.1} ms, a step of the slider {:.2} ms (medians; frames built headless)",
                r.episodes,
                r.open_ms,
                r.select_ms,
                r.step_ms
            );
            return Ok(());
        }
        BenchCommand::Gui { demos, .. } => {
            let model = demos.join("model");
            let paths = foldsformer_gui::app::Paths { demos, model, recordings: None };
            let r = foldsformer_gui::bench::bench_gui(paths).map_err(anyhow::Error::msg)?;
            say!(
                "gui: first frame {:.0} ms after start; {} frames in {:.2} s of animated folds, median frame {:.1} ms ({:.0} frames/s), of which building it {:.1} ms",
                r.startup_ms,
                r.frames,
                r.animation_s,
                r.median_frame_ms,
                1000.0 / r.median_frame_ms,
                r.median_build_ms
            );
            return Ok(());
        }
    };
    let cfg = match preset.as_str() {
        "paper" => FoldsformerConfig::paper(),
        "cpu" => FoldsformerConfig::cpu(),
        path if std::path::Path::new(path).is_file() => {
            foldsformer_record::checkpoint::read_train_config(std::path::Path::new(path))?.network()?
        }
        other => bail!("--preset {other:?}: use paper, cpu or the path of a training configuration"),
    };
    if runs < 5 {
        bail!("--runs must be at least 5 (got {runs})");
    }
    if batch == 0 {
        bail!("--batch must be at least 1");
    }
    let dev = parse_device(&device).context("--device")?;
    let device = device_name(&dev);
    let varmap = init_varmap(&cfg, 0, &dev)?;
    let model = Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &dev))?;
    let n = cfg.img_px;
    let params = param_count(&cfg);
    let print = |line: Line| -> Result<()> {
        if json {
            say!("{}", serde_json::to_string(&line)?);
        } else {
            say!(
                "{:<18} {:<6} {:<6} batch {:>3}  median {:>9.2} ms{}",
                line.bench,
                line.preset,
                line.device,
                line.batch,
                line.median_ms,
                line.samples_per_s.map(|s| format!("  {s:.1} samples/s")).unwrap_or_default()
            );
        }
        Ok(())
    };
    let timed = |f: &mut dyn FnMut() -> Result<()>| median_ms(runs, &dev, f);
    let x1 = Tensor::rand(0f32, 1f32, (1, cfg.frames, n, n), &dev)?;
    for (bench, capture) in [("forward", false), ("forward_attention", true)] {
        let median_ms = timed(&mut || model.forward(&x1, capture).map(|_| ()).map_err(Into::into))?;
        print(Line { bench, preset: &preset, device: &device, batch: 1, median_ms, params, samples_per_s: None })?;
    }
    // A closed-loop step: the demonstration was encoded once (it does not
    // change within an episode), so a step is the observation's pass alone.
    let goals = model.encode_goals(&x1.narrow(1, 1, cfg.frames - 1)?, false)?;
    let obs = x1.narrow(1, 0, 1)?;
    let encode_ms =
        timed(&mut || model.encode_goals(&x1.narrow(1, 1, cfg.frames - 1)?, false).map(|_| ()).map_err(Into::into))?;
    let step_ms = timed(&mut || model.forward_encoded(&obs, &goals, false).map(|_| ()).map_err(Into::into))?;
    for (bench, median_ms) in [("encode_demo", encode_ms), ("forward_step", step_ms)] {
        print(Line { bench, preset: &preset, device: &device, batch: 1, median_ms, params, samples_per_s: None })?;
    }
    let ms = train_step_ms(&model, &varmap, &cfg, batch, runs, &dev)?;
    print(Line {
        bench: "train_step",
        preset: &preset,
        device: &device,
        batch,
        median_ms: ms,
        params,
        samples_per_s: Some(batch as f64 * 1000.0 / ms),
    })
}

/// Our forward pass (batch 1) and training step (batch `batch`), medians
/// of `runs` after a warm-up (ms): the figures `side_by_side` compares.
fn our_figures(cfg: &FoldsformerConfig, batch: usize, runs: usize) -> Result<(f64, f64)> {
    let dev = candle_core::Device::Cpu;
    let varmap = init_varmap(cfg, 0, &dev)?;
    let model = Foldsformer::new(cfg, VarBuilder::from_varmap(&varmap, DType::F32, &dev))?;
    let n = cfg.img_px;
    let x1 = Tensor::rand(0f32, 1f32, (1, cfg.frames, n, n), &dev)?;
    let forward = median_ms(runs, &dev, &mut || model.forward(&x1, false).map(|_| ()).map_err(Into::into))?;
    Ok((forward, train_step_ms(&model, &varmap, cfg, batch, runs, &dev)?))
}

/// The median of `runs` calls of `f` after a warm-up (ms); each call waits
/// for the device to finish (a GPU runs its kernels asynchronously).
fn median_ms(runs: usize, dev: &candle_core::Device, f: &mut dyn FnMut() -> Result<()>) -> Result<f64> {
    f()?;
    synchronize(dev)?;
    let times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f()?;
            synchronize(dev)?;
            Ok(t.elapsed().as_secs_f64() * 1000.0)
        })
        .collect::<Result<_>>()?;
    Ok(crate::sim_cmd::stats(times).0)
}

/// The trainer's own step on random data of `batch` samples (stable BCE on
/// both heads, backward, Adam), timed as `median_ms` times.
fn train_step_ms(
    model: &Foldsformer,
    varmap: &candle_nn::VarMap,
    cfg: &FoldsformerConfig,
    batch: usize,
    runs: usize,
    dev: &candle_core::Device,
) -> Result<f64> {
    let n = cfg.img_px;
    let xb = Tensor::rand(0f32, 1f32, (batch, cfg.frames, n, n), dev)?;
    let target = Tensor::rand(0f32, 1f32, (batch, 1, n, n), dev)?;
    let vars = varmap
        .data()
        .lock()
        .map_err(|_| anyhow::anyhow!("poisoned parameters"))?
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let mut opt = Adam::new(OptimizerConfig::default(), vars)?;
    median_ms(runs, dev, &mut || {
        let out = model.forward(&xb, false)?;
        let loss = (bce_with_logits(&out.pick_logits, &target)? + bce_with_logits(&out.place_logits, &target)?)?;
        opt.update(&loss.backward()?)?;
        Ok(())
    })
}

/// The PyTorch reference's figures, from its script's JSON lines (ms).
fn torch_figures(
    script: &std::path::Path,
    preset: &str,
    batch: usize,
    runs: usize,
    threads: usize,
    params: usize,
) -> Result<(f64, f64)> {
    let dir = script.parent().unwrap_or(std::path::Path::new("."));
    let out = std::process::Command::new("python3")
        .arg(script.file_name().unwrap_or_default())
        .args(["--preset", preset, "--batch", &batch.to_string(), "--runs", &runs.to_string()])
        .args(["--threads", &threads.to_string()])
        .current_dir(dir)
        .output()
        .with_context(|| "cannot run python3 (the PyTorch side needs python3 with torch: pip install -r tests/python/requirements.txt)")?;
    if !out.status.success() {
        bail!(
            "{} failed (pip install -r tests/python/requirements.txt gives it torch):\n{}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let mut forward = None;
    let mut train = None;
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: serde_json::Value =
            serde_json::from_str(line).with_context(|| format!("{}: not JSON: {line}", script.display()))?;
        if v["params"].as_u64() != Some(params as u64) {
            bail!(
                "{} times a network of {} parameters, ours has {params}: the reference's presets (PRESETS) no \
                 longer match core/policy's",
                script.display(),
                v["params"]
            );
        }
        match v["bench"].as_str() {
            Some("forward") => forward = v["median_ms"].as_f64(),
            Some("train_step") => train = v["median_ms"].as_f64(),
            _ => {}
        }
    }
    match (forward, train) {
        (Some(f), Some(t)) => Ok((f, t)),
        _ => bail!("{} printed no forward and train_step figures", script.display()),
    }
}

/// `bench model --torch ROUNDS`: ours and the PyTorch reference, alternating,
/// on the same shapes, batch and thread count; the medians over the rounds
/// and their ratios.
fn side_by_side(
    preset: &str,
    batch: usize,
    runs: usize,
    rounds: usize,
    script: &std::path::Path,
    device: &str,
) -> Result<()> {
    let cfg = match preset {
        "paper" => FoldsformerConfig::paper(),
        "cpu" => FoldsformerConfig::cpu(),
        other => bail!("--torch compares the cpu and paper presets (the reference knows those), not {other:?}"),
    };
    if device != "cpu" {
        bail!("--torch compares on the CPU only (got --device {device})");
    }
    if runs < 5 || batch == 0 || rounds == 0 {
        bail!("--runs must be at least 5, --batch and --torch at least 1");
    }
    if !script.is_file() {
        bail!("{}: no such script: run from the repository's root, or give --torch-script", script.display());
    }
    let threads = candle_core::utils::get_num_threads();
    say!(
        "{preset} preset, {} parameters, {threads} threads, {} matrix products; forward at batch 1, training step at batch {batch}; medians of {runs} runs a round",
        param_count(&cfg),
        foldsformer_policy::device::cpu_matmul_kernels()
    );
    let mut ours = (Vec::new(), Vec::new());
    let mut theirs = (Vec::new(), Vec::new());
    for round in 1..=rounds {
        let (f, t) = our_figures(&cfg, batch, runs)?;
        let (tf, tt) = torch_figures(script, preset, batch, runs, threads, param_count(&cfg))?;
        say!("round {round}: forward {f:.1} ms (PyTorch {tf:.1}), training step {t:.1} ms (PyTorch {tt:.1})");
        ours.0.push(f);
        ours.1.push(t);
        theirs.0.push(tf);
        theirs.1.push(tt);
    }
    let median = |v: &[f64]| crate::sim_cmd::stats(v.to_vec()).0;
    say!("| figure | ours | PyTorch | ours / PyTorch |");
    say!("|---|---|---|---|");
    for (name, a, b) in
        [("forward, batch 1", &ours.0, &theirs.0), (&*format!("training step, batch {batch}"), &ours.1, &theirs.1)]
    {
        let (a, b) = (median(a), median(b));
        say!("| {preset} {name} | {a:.1} ms | {b:.1} ms | {:.2} |", a / b);
    }
    Ok(())
}
