//! `foldsformer eval`: the paper's evaluation protocol on our simulator.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use foldsformer_lab::policies::{Learned, Oracle, RandomCorner, Replay};
use foldsformer_lab::{
    EpisodeObserver, EvalCase, LabError, Observers, Place, Policy, Reading, Report, Setup, Views, evaluate_observed,
};
use foldsformer_record::archive::{ArchiveObserver, RunInfo};
use foldsformer_sim::Task;
use foldsformer_stream::RerunObserver;

/// Runs each configuration closed loop for the task's step count and
/// compares the final cloth with the scripted demonstrator's.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The task.
    #[arg(long)]
    task: Task,
    /// oracle, random-corner, replay, or a checkpoint file of the network.
    #[arg(long)]
    policy: String,
    /// The general demonstration folder [default: demos/TASK].
    #[arg(long)]
    demo: Option<PathBuf>,
    /// `paper` (the 40 configurations of SPEC section 10), `validation` (40
    /// others, held out for choosing options; ours), `pose` (ours: the full
    /// circle every 15 deg, sizes 44 to 64 wherever the cloth lies in view),
    /// `pose-validation` (held out from `pose`) or a JSON file listing
    /// configurations (see docs/EVALUATION.md).
    #[arg(long, default_value = "paper")]
    configs: String,
    /// Worker threads [default: the machine's cores]; results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Where the JSON report goes.
    #[arg(long)]
    out: PathBuf,
    /// A network's attention maps go into each episode's archive too (the
    /// Evaluation view shows them; slower).
    #[arg(long)]
    attention: bool,
    /// Where a network's place may go: `anywhere` (the paper's: the place
    /// heatmap's maximum) or `on-cloth` (ours: its maximum over the cloth;
    /// see docs/RESULTS.md#limit-place-edge); `anywhere-subpixel` and
    /// `on-cloth-subpixel` then read that peak to a fraction of a pixel
    /// (ours; docs/RESULTS.md#limit-subpixel).
    #[arg(long, default_value = "anywhere")]
    place: Place,
    /// Which views of the observation a network reads, their heatmaps
    /// averaged: `one` (the paper's: the image as it is); ours: `tta` (nine,
    /// turned and shifted as in training), `wide` (nine, shifted 8 px at
    /// 224), `patch` (sixteen, shifted by quarters of a patch), `quarter`
    /// (one, a rectangle standing outside the network's window turned a
    /// quarter into it), `canonical` (one, the cloth turned and zoomed into
    /// the paper's 0 to 60 deg and 50 to 59 particles). See
    /// docs/RESULTS.md#limit-views and #generalisation.
    #[arg(long, default_value = "one")]
    views: Views,
    #[command(flatten)]
    archive: crate::recording::ArchiveArgs,
    #[command(flatten)]
    rerun: crate::recording::RerunArgs,
}

/// A network policy's name in reports and archives: its checkpoint, the
/// weights' digest, and how its heatmaps are read where that is not the paper's.
pub(crate) fn learned_name(checkpoint: &str, digest: &str, reading: Reading) -> String {
    format!("foldsformer:{checkpoint}@{digest}{}", reading.suffix())
}

/// The general demonstration of `task` in `demo` (`--demo`), or the shipped
/// one, `demos/TASK`, with the folder read; one that shows another task is
/// an error.
pub(crate) fn read_task_demo(task: Task, demo: Option<&Path>) -> Result<(foldsformer_lab::Demonstration, PathBuf)> {
    let demo_dir = demo.map_or_else(|| PathBuf::from("demos").join(task.name()), Path::to_path_buf);
    let demo = foldsformer_record::read_demo(&demo_dir).with_context(|| format!("--demo {}", demo_dir.display()))?;
    if demo.task != task {
        bail!("--demo {}: it demonstrates {}, not {task}", demo_dir.display(), demo.task);
    }
    Ok((demo, demo_dir))
}

/// The policy `name` (oracle, random-corner, replay, or a checkpoint's run
/// folder) as a factory of fresh instances, one per episode.
pub(crate) fn make_policy(name: &str, reading: Reading) -> Result<Box<dyn Fn() -> Box<dyn Policy> + Sync>> {
    make_policy_capturing(name, reading, false)
}

/// `make_policy`; with `attention`, a network captures its attention maps
/// at every step (for the archives; slower).
pub(crate) fn make_policy_capturing(
    name: &str,
    reading: Reading,
    attention: bool,
) -> Result<Box<dyn Fn() -> Box<dyn Policy> + Sync>> {
    let scripted: Option<Box<dyn Fn() -> Box<dyn Policy> + Sync>> = match name {
        "oracle" => Some(Box::new(|| Box::new(Oracle::default()) as Box<dyn Policy>)),
        "random-corner" => Some(Box::new(|| Box::new(RandomCorner::default()) as Box<dyn Policy>)),
        "replay" => Some(Box::new(|| Box::new(Replay) as Box<dyn Policy>)),
        _ => None,
    };
    if let Some(factory) = scripted {
        if reading.place != Place::Anywhere {
            bail!(
                "--place {}: only a network's place is decoded from a heatmap; give a checkpoint as --policy, or leave --place out",
                reading.place
            );
        }
        if reading.views != Views::One {
            bail!("--views: only a network reads the observation; give a checkpoint as --policy, or leave --views out");
        }
        return Ok(factory);
    }
    let path = name;
    if !Path::new(path).exists() {
        bail!(
            "--policy {path:?}: not a policy name (oracle, random-corner, replay) and no such checkpoint (a run folder of `foldsformer train`)"
        );
    }
    let (model, ckpt) =
        foldsformer_record::checkpoint::load_model(Path::new(path)).with_context(|| format!("--policy {path}"))?;
    let model = std::sync::Arc::new(model);
    let name = learned_name(path, &ckpt.state.weights_digest, reading);
    Ok(Box::new(move || {
        let mut p = Learned::new(model.clone(), name.clone());
        p.set_reading(reading);
        p.capture_attention = attention;
        Box::new(p) as Box<dyn Policy>
    }))
}

fn read_cases(task: Task, configs: &str) -> Result<Vec<EvalCase>> {
    if let Some(cases) = foldsformer_lab::named_cases(task, configs) {
        return Ok(cases);
    }
    let text =
        std::fs::read_to_string(configs).with_context(|| format!("--configs {configs}: cannot read the file"))?;
    let cases: Vec<EvalCase> = serde_json::from_str(&text)
        .with_context(|| format!("--configs {configs}: not a JSON list of configurations (see docs/EVALUATION.md)"))?;
    Ok(cases)
}

pub fn run(args: EvalArgs) -> Result<()> {
    let factory =
        make_policy_capturing(&args.policy, Reading { place: args.place, views: args.views }, args.attention)?;
    let (demo, _) = read_task_demo(args.task, args.demo.as_deref())?;
    let cases = read_cases(args.task, &args.configs)?;
    foldsformer_lab::check_cases(args.task, &cases, &foldsformer_lab::Setup::default())
        .with_context(|| format!("--configs {}", args.configs))?;
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    // Fail on an unwritable output before the long run, not after it.
    if args.out.is_dir() {
        bail!(
            "--out {}: is a folder; give the report's file name, for example {}/report.json",
            args.out.display(),
            args.out.display()
        );
    }
    let out_dir = args.out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("--out {}: cannot create its folder", args.out.display()))?;
    let tmp = args.out.with_extension("json.tmp");
    std::fs::write(&tmp, b"").with_context(|| format!("--out {}: the folder is not writable", args.out.display()))?;
    std::fs::remove_file(&tmp).with_context(|| format!("--out {}: the folder is not writable", args.out.display()))?;
    let total = cases.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let bar = crate::progress::Progress::new("configurations", total as u64);
    let progress = |k: usize| {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        bar.tick(d as u64, &format!(" (configuration {k})"));
    };
    let setup = Setup::default();
    let run_id = crate::recording::run_id("eval", args.task.name());
    let archive_dir = args.archive.dir(&run_id);
    let interrupt = crate::recording::interrupt_flag()?;
    let policy_name = factory().name();
    let streamer = args.rerun.open(&run_id)?;
    let stream_config = args.rerun.config(true);
    let observe = |k: usize| -> Box<dyn EpisodeObserver> {
        let mut observers = Observers::default();
        let case = &cases[k];
        let name = format!("eval {} configuration {k}: {} rotated {} deg", args.task, case.cloth, case.rotate_deg);
        match streamer.recording(&format!("{k:03}"), &name) {
            Ok(Some(rec)) => observers.0.push(Box::new(RerunObserver::new(
                rec,
                setup.camera,
                stream_config.clone(),
                format!("{run_id}: {name}, policy {policy_name}"),
            ))),
            Ok(None) => {}
            Err(e) => eprintln!("configuration {k} is not streamed: {e}"),
        }
        match &archive_dir {
            None => {}
            Some(dir) => {
                let run = RunInfo {
                    command: "eval".into(),
                    task: Some(args.task.name().into()),
                    cloth: serde_json::to_string(&case.spec()).unwrap_or_default(),
                    seed: case.seed,
                    policy: policy_name.clone(),
                    checkpoint: policy_name.rsplit_once('@').map(|(_, d)| d.to_string()),
                    program_version: env!("CARGO_PKG_VERSION").into(),
                    extra: [("configuration".to_string(), k.to_string()), ("run_id".to_string(), run_id.clone())]
                        .into(),
                };
                let path = dir.join(format!("{}-{k:03}.mcap", args.task.name()));
                observers
                    .0
                    .push(Box::new(ArchiveObserver::new(&path, run, setup.camera).with_interrupt(interrupt.clone())));
            }
        }
        Box::new(observers)
    };
    let started = std::time::Instant::now();
    let report = evaluate_observed(args.task, factory.as_ref(), &demo, &cases, &setup, threads, &progress, &observe);
    bar.finish();
    let report = match report {
        Err(LabError::Interrupted { steps }) => {
            eprintln!(
                "interrupted after {steps} of {total} configurations; no report written{}",
                archive_dir
                    .as_ref()
                    .map_or(String::new(), |d| format!("; the archives in {} hold the completed steps", d.display()))
            );
            crate::recording::close_stream(streamer, true)?;
            std::process::exit(130);
        }
        r => r?,
    };
    std::fs::write(&tmp, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &args.out).with_context(|| format!("writing {}", args.out.display()))?;
    say!("{}", Report::TABLE_HEADER);
    say!("{}", report.table_row());
    say!(
        "{} configurations in {:.1} s on {threads} threads; report in {}{}",
        total,
        started.elapsed().as_secs_f64(),
        args.out.display(),
        archive_dir.map_or(String::new(), |d| format!("; episode archives in {}", d.display()))
    );
    crate::recording::close_stream(streamer, false)
}
