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
        BenchCommand::Model { preset, batch, runs, json, device } => (preset, batch, runs, json, device),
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
    // The median of `runs` calls after a warm-up (ms); each call waits for
    // the device to finish (a GPU runs its kernels asynchronously).
    let timed = |f: &mut dyn FnMut() -> Result<()>| -> Result<f64> {
        f()?;
        synchronize(&dev)?;
        let times: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                f()?;
                synchronize(&dev)?;
                Ok(t.elapsed().as_secs_f64() * 1000.0)
            })
            .collect::<Result<_>>()?;
        Ok(crate::sim_cmd::stats(times).0)
    };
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
    let xb = Tensor::rand(0f32, 1f32, (batch, cfg.frames, n, n), &dev)?;
    let target = Tensor::rand(0f32, 1f32, (batch, 1, n, n), &dev)?;
    // The trainer's own step: stable BCE on both heads, backward, Adam.
    let vars = varmap
        .data()
        .lock()
        .map_err(|_| anyhow::anyhow!("poisoned parameters"))?
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let mut opt = Adam::new(OptimizerConfig::default(), vars)?;
    let ms = timed(&mut || {
        let out = model.forward(&xb, false)?;
        let loss = (bce_with_logits(&out.pick_logits, &target)? + bce_with_logits(&out.place_logits, &target)?)?;
        opt.update(&loss.backward()?)?;
        Ok(())
    })?;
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
