//! `foldsformer train`: trains Foldsformer on dataset folders, with
//! checkpoints in the run folder, `--resume` and `--init`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use foldsformer_policy::PolicyError;
use foldsformer_policy::train::resample::resample_grid;
use foldsformer_policy::train::{EpochRecord, Outcome, StepReport, TrainHooks, Trainer};
use foldsformer_record::checkpoint::{STATE_FILE, read_checkpoint, read_moments, read_train_config, write_checkpoint};
use foldsformer_record::training_data::load_training_set;

use crate::progress::Progress;

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Training configuration (TOML; format in docs/TRAINING.md).
    #[arg(long)]
    config: PathBuf,
    /// Dataset folder written by `datagen` (repeat to train on several).
    #[arg(long, required = true)]
    data: Vec<PathBuf>,
    /// Run folder: checkpoints, the configuration as run, the losses.
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start from the weights of this checkpoint (a run folder) instead of the seed.
    #[arg(long, conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Where to compute: cpu, or cuda / cuda:N (the N-th GPU) in a build with
    /// `--features cuda`. A run may resume on another device than it began on.
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Where the loss curves go (Rerun): off, save[:PATH.rrd], spawn, connect[:URL] or serve
    /// [default: save to recordings/RUN-ID.rrd; the FOLDSFORMER_RERUN variable sets another].
    #[arg(long, default_value = "save", env = "FOLDSFORMER_RERUN")]
    rerun: foldsformer_stream::Target,
}

/// Progress, checkpoints and Ctrl-C.
struct Hooks<'a> {
    out: &'a Path,
    progress: Progress,
    interrupted: Arc<AtomicBool>,
    start: Instant,
    samples: u64,
    curves: Option<foldsformer_stream::TrainingLog>,
    last_step: u64,
}

impl TrainHooks for Hooks<'_> {
    fn step(&mut self, r: &StepReport) {
        self.samples += 1;
        self.last_step = r.step;
        if let Some(Err(e)) = self.curves.as_ref().map(|c| c.step(r.step, r.loss)) {
            eprintln!("{e}; the loss curves stop here");
            self.curves = None;
        }
        self.progress.tick(
            r.step,
            &format!(
                " (epoch {} batch {}/{}, loss {:.4}, {:.1} samples/s)",
                r.epoch + 1,
                r.batch,
                r.batches,
                r.loss,
                r.samples_per_s
            ),
        );
    }

    fn epoch(&mut self, r: &EpochRecord) {
        let val = r.val_loss.map_or("no validation data".to_string(), |v| format!("validation loss {v:.4}"));
        eprintln!("epoch {}: training loss {:.4}, {val}, {:.0} s", r.epoch + 1, r.train_loss, r.seconds);
        if let Some(Err(e)) = self.curves.as_ref().map(|c| c.epoch(self.last_step, r.epoch, r.train_loss, r.val_loss)) {
            eprintln!("{e}; the loss curves stop here");
            self.curves = None;
        }
    }

    fn save(&mut self, trainer: &Trainer) -> Result<(), PolicyError> {
        write_checkpoint(self.out, trainer).map_err(|e| PolicyError::Input(format!("cannot write the checkpoint: {e}")))
    }

    fn stop(&mut self) -> bool {
        self.interrupted.load(Ordering::SeqCst)
    }
}

pub fn run(args: TrainArgs) -> Result<()> {
    let cfg = read_train_config(&args.config)?;
    let net = cfg.network()?;
    let device = foldsformer_policy::parse_device(&args.device).context("--device")?;
    let has_run = args.out.join(STATE_FILE).exists();
    if has_run && !args.resume {
        bail!(
            "{} already holds a training run: pass --resume to continue it, or choose another --out",
            args.out.display()
        );
    }
    if args.resume && !has_run {
        bail!("--resume: {} holds no checkpoint ({STATE_FILE}); drop --resume to start a run", args.out.display());
    }
    if cfg.threads == 0 {
        return train(args, cfg, net, device);
    }
    // The matrix products run on the rayon pool they are called from: a
    // pool of the configuration's threads of its own, not the process's
    // global one (`recipe run` trains several runs in one process).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .context("cannot start the training's threads")?;
    pool.install(move || train(args, cfg, net, device))
}

fn train(
    args: TrainArgs,
    cfg: foldsformer_policy::train::TrainConfig,
    net: foldsformer_policy::FoldsformerConfig,
    device: candle_core::Device,
) -> Result<()> {
    let dirs: Vec<&Path> = args.data.iter().map(PathBuf::as_path).collect();
    let reading = Progress::new("episodes read", 0);
    let set = load_training_set(&dirs, net.img_px, &|_, _| {})?;
    reading.finish();
    let sources: Vec<String> = args.data.iter().map(|d| d.display().to_string()).collect();
    let mut trainer = if args.resume {
        let ckpt = read_checkpoint(&args.out)?;
        let moments = read_moments(&ckpt)?;
        Trainer::resume(&cfg, &set, &sources, ckpt.state, &ckpt.weights, &moments, &device)
            .with_context(|| format!("cannot resume the run in {}", args.out.display()))?
    } else {
        let init = match &args.init {
            Some(p) => {
                let c = read_checkpoint(p).with_context(|| format!("--init {}", p.display()))?;
                let origin = p.display().to_string();
                let from = &c.state.network;
                let weights = if from.img_px != net.img_px {
                    // Another input size, the same network otherwise: the
                    // position embedding is resampled to the new grid.
                    let moved = resample_grid(&c.weights, from, &net, &origin).context("--init")?;
                    eprintln!(
                        "--init {origin}: {} px there, {} px here: position embedding resampled from {g0} x {g0} to {g1} x {g1} patches",
                        from.img_px,
                        net.img_px,
                        g0 = from.grid(),
                        g1 = net.grid()
                    );
                    moved
                } else {
                    c.weights
                };
                Some((weights, origin))
            }
            None => None,
        };
        Trainer::new(&cfg, &set, &sources, init.as_ref().map(|(w, o)| (w, o.clone())), &device)?
    };
    let (train, val) = trainer.samples();
    eprintln!(
        "training {:?} ({} px, {} parameters) on {}, {} trajectories: {} training and {} validation samples ({} left out: label out of view); run folder {}",
        net.variant,
        net.img_px,
        foldsformer_policy::init::param_count(&net),
        if device.is_cpu() {
            format!("cpu ({} matrix products)", foldsformer_policy::device::cpu_matmul_kernels())
        } else {
            foldsformer_policy::device_name(&device)
        },
        set.trajectories.len(),
        train.len(),
        val.len(),
        trainer.samples_outside(),
        args.out.display()
    );
    let total_steps = (cfg.epochs * train.len().div_ceil(cfg.batch)) as u64;
    let interrupted = crate::recording::interrupt_flag()?;
    let run_name = args.out.file_name().map_or("run".into(), |n| n.to_string_lossy().into_owned());
    let streamer = crate::recording::open_stream(&args.rerun, &crate::recording::run_id("train", &run_name))?;
    let curves = match streamer.recording("", &format!("training {}", args.out.display()))? {
        Some(rec) => {
            let c = foldsformer_stream::TrainingLog::new(rec)?;
            // A resumed run shows its whole history.
            let state = trainer.state();
            for h in &state.history {
                c.step(h.step, h.loss)?;
            }
            Some(c)
        }
        None => None,
    };
    let mut hooks = Hooks {
        out: &args.out,
        progress: Progress::new("steps", total_steps),
        interrupted,
        start: Instant::now(),
        samples: 0,
        curves,
        last_step: 0,
    };
    if !args.resume {
        // The first checkpoint before any step: the run folder is complete from the start.
        hooks.save(&trainer)?;
    }
    let outcome = trainer.run(&mut hooks)?;
    hooks.progress.finish();
    if let Some(c) = hooks.curves.take() {
        c.flush();
    }
    let stopped = outcome == Outcome::Stopped;
    crate::recording::close_stream(streamer, stopped)?;
    let state = trainer.state();
    let last = state.epochs.last();
    match outcome {
        Outcome::Complete => {
            say!(
                "trained {} steps in {:.0} s (this session {:.0} s): final training loss {}, validation loss {}; checkpoint {}",
                state.step,
                state.seconds,
                hooks.start.elapsed().as_secs_f64(),
                last.map_or("-".into(), |e| format!("{:.4}", e.train_loss)),
                last.and_then(|e| e.val_loss).map_or("-".into(), |v| format!("{v:.4}")),
                args.out.display()
            );
            Ok(())
        }
        Outcome::Stopped => {
            eprintln!(
                "stopped at step {} of {total_steps}; continue with: foldsformer train --config {} --data ... --out {} --resume",
                state.step,
                args.config.display(),
                args.out.display()
            );
            std::process::exit(130);
        }
    }
}
