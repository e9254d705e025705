//! `foldsformer datagen ...`: training data, resumable and shardable.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use foldsformer_lab::Setup;
use foldsformer_lab::datagen::{RandomPlan, expert_trajectory, random_trajectory};
use foldsformer_lab::on_policy::on_policy_trajectory;
use foldsformer_record::dataset::{Manifest, ShardRun, parse_shard, run_shard};
use foldsformer_sim::Task;

use foldsformer_lab::{Place, Reading, Views};

#[derive(Debug, Subcommand)]
pub enum DatagenCommand {
    /// Random corner-biased pick-and-places on random cloths (pre-training data).
    Random {
        /// Trajectories (one random initial configuration each).
        #[arg(long, default_value_t = 1000)]
        configs: u64,
        /// Actions per trajectory.
        #[arg(long, default_value_t = 8)]
        horizon: usize,
        /// Probability that a pick is one of the cloth's corners.
        #[arg(long, default_value_t = 0.8)]
        corner_bias: f64,
        #[command(flatten)]
        common: Common,
    },
    /// The task's scripted demonstrator on random cloths (fine-tuning data).
    Expert {
        /// The task.
        #[arg(long)]
        task: Task,
        /// Trajectories.
        #[arg(long, default_value_t = 100)]
        episodes: u64,
        #[command(flatten)]
        common: Common,
    },
    /// A policy folds random cloths of the task, prompted by the general demonstration as in `eval`;
    /// every observation it meets is labelled with the demonstrator's action from it (DAgger's
    /// relabelling: fine-tuning data from the states the policy's own mistakes lead to). Episode k
    /// has the cloth of `datagen expert` episode k with the same seed and window.
    OnPolicy {
        /// The task.
        #[arg(long)]
        task: Task,
        /// The acting policy: a run folder of `foldsformer train` (or oracle, random-corner, replay).
        #[arg(long)]
        policy: String,
        /// How the policy's place is decoded (as `eval --place`).
        #[arg(long, default_value = "anywhere")]
        place: Place,
        /// Which views of the observation it reads (as `eval --views`).
        #[arg(long, default_value = "one")]
        views: Views,
        /// The general demonstration that prompts it [default: demos/TASK].
        #[arg(long)]
        demo: Option<PathBuf>,
        /// Trajectories.
        #[arg(long, default_value_t = 100)]
        episodes: u64,
        #[command(flatten)]
        common: Common,
    },
}

#[derive(Debug, Args)]
pub struct Common {
    /// Seed of the whole run; trajectory k depends only on it and k.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder; a rerun into it skips the episodes already there.
    #[arg(long)]
    out: PathBuf,
    /// Make only the episodes whose index is I modulo N (I/N, 0-based).
    #[arg(long, default_value = "0/1")]
    shard: String,
    /// Worker threads [default: the machine's cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Smallest cloth side (particles).
    #[arg(long, default_value_t = 50)]
    min_side: usize,
    /// Largest cloth side (particles).
    #[arg(long, default_value_t = 59)]
    max_side: usize,
    /// Initial rotations are drawn from U(MIN, MAX) deg about the vertical axis [default: -45,45, the
    /// paper's]. A square looks the same turned by 90 deg, so a window 90 deg wide is the most that
    /// keeps "which corner is corner 0" visible in the image.
    #[arg(long, value_name = "MIN,MAX", default_value = "-45,45", allow_hyphen_values = true)]
    rotate_deg: String,
    /// Whose corners the demonstrator acts on (expert and on-policy data): pose-canonical relabels
    /// a square by quarter turns, a rectangle by half turns, into the window around 22.5 deg, so that
    /// one picture always gets one label and any window, the full circle included, can be trained
    /// on; particles is the label-based demonstrator of the shipped lineage. Random data names no
    /// corners and ignores it.
    #[arg(long, default_value = "pose-canonical")]
    labels: foldsformer_sim::Labelling,
    /// Where a Rerun recording of the episodes made goes: off, save[:PATH.rrd], spawn, connect[:URL] or
    /// serve [default: off: a thousand episodes make gigabytes; the FOLDSFORMER_RERUN variable sets another].
    #[arg(long, default_value = "off", env = "FOLDSFORMER_RERUN")]
    rerun: foldsformer_stream::Target,
}

/// `--rotate-deg MIN,MAX`: two finite angles (deg), MIN <= MAX, at most a turn apart.
fn parse_rotate_deg(text: &str) -> Result<[f64; 2]> {
    let bad = || {
        anyhow::anyhow!(
            "--rotate-deg {text}: give MIN,MAX in degrees with MIN <= MAX and at most 360 apart, for example -15,75"
        )
    };
    let (lo, hi) = text.split_once(',').ok_or_else(bad)?;
    let lo: f64 = lo.trim().parse().map_err(|_| bad())?;
    let hi: f64 = hi.trim().parse().map_err(|_| bad())?;
    if !lo.is_finite() || !hi.is_finite() || lo > hi || hi - lo > 360.0 {
        return Err(bad());
    }
    Ok([lo, hi])
}

pub fn run(command: DatagenCommand) -> Result<()> {
    let setup = Setup::default();
    let (DatagenCommand::Random { common, .. }
    | DatagenCommand::Expert { common, .. }
    | DatagenCommand::OnPolicy { common, .. }) = &command;
    let rotate_deg = parse_rotate_deg(&common.rotate_deg)?;
    let cloths = |common: &Common| RandomPlan {
        min_side: common.min_side,
        max_side: common.max_side,
        rotate_deg,
        labels: common.labels,
        ..RandomPlan::default()
    };
    // The acting policy of an on-policy run, its demonstration, and its name.
    let mut actor = None;
    let (kind, task, total, plan, common) = match command {
        DatagenCommand::Random { configs, horizon, corner_bias, common } => {
            if !(0.0..=1.0).contains(&corner_bias) {
                bail!("--corner-bias {corner_bias}: give a probability between 0 and 1");
            }
            if horizon == 0 {
                bail!("--horizon must be at least 1");
            }
            // Random picks name no corners: the plan says particles, as every random dataset's has.
            let plan = RandomPlan {
                horizon,
                corner_bias,
                min_side: common.min_side,
                max_side: common.max_side,
                rotate_deg,
                labels: foldsformer_sim::Labelling::Particles,
            };
            ("random", None, configs, plan, common)
        }
        DatagenCommand::Expert { task, episodes, common } => ("expert", Some(task), episodes, cloths(&common), common),
        DatagenCommand::OnPolicy { task, policy, place, views, demo, episodes, common } => {
            let factory = crate::eval_cmd::make_policy(&policy, Reading { place, views })?;
            let (demo, _) = crate::eval_cmd::read_task_demo(task, demo.as_deref())?;
            let name = factory().name();
            actor = Some((factory, demo, name));
            ("on-policy", Some(task), episodes, cloths(&common), common)
        }
    };
    if common.min_side < 2
        || common.max_side < common.min_side
        || common.max_side > foldsformer_sim::cloth::MAX_GRID_SIDE
    {
        bail!(
            "--min-side {} --max-side {}: give 2 <= min <= max <= {}",
            common.min_side,
            common.max_side,
            foldsformer_sim::cloth::MAX_GRID_SIDE
        );
    }
    let shard = parse_shard(&common.shard).map_err(anyhow::Error::msg)?;
    let threads = common.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    // An on-policy run's plan names its policy too: resuming with another is refused.
    let plan_json = match &actor {
        None => serde_json::to_value(plan)?,
        Some((_, _, name)) => serde_json::json!({ "cloths": plan, "policy": name }),
    };
    let manifest = Manifest {
        format: "foldsformer-dataset".into(),
        version: foldsformer_record::dataset::DATASET_VERSION,
        kind: kind.into(),
        task,
        seed: common.seed,
        episodes_total: total,
        shard: [shard.0, shard.1],
        plan: plan_json.clone(),
        episodes: Vec::new(),
        program_version: env!("CARGO_PKG_VERSION").into(),
    };
    let seed = common.seed;
    let run_id = crate::recording::run_id("datagen", task.map_or(kind, |t| t.name()));
    let streamer = crate::recording::open_stream(&common.rerun, &run_id)?;
    let make = |index: u64| {
        let traj = match (task, &actor) {
            (None, _) => random_trajectory(seed, index, &plan, &setup.sim, &setup.pick, setup.camera),
            (Some(task), None) => expert_trajectory(task, seed, index, &plan, &setup.sim, &setup.pick, setup.camera),
            (Some(task), Some((factory, demo, _))) => {
                on_policy_trajectory(task, seed, index, &plan, &setup, factory().as_mut(), demo)
            }
        };
        let traj = traj.map_err(|e| e.to_string())?;
        let name = format!("{kind} episode {index}: {} rotated {} deg", traj.cloth.shape, traj.cloth.rotate_deg);
        // A failed stream costs the view, not the dataset.
        match streamer.recording(&format!("{index:06}"), &name) {
            Ok(Some(rec)) => {
                if let Err(e) = foldsformer_stream::trajectory(rec, &traj, &format!("{run_id}: {name}")) {
                    eprintln!("episode {index} is not streamed: {e}");
                }
            }
            Ok(None) => {}
            Err(e) => eprintln!("episode {index} is not streamed: {e}"),
        }
        Ok(traj)
    };
    let started = std::time::Instant::now();
    let mine = (0..total).filter(|k| k % shard.1 == shard.0).count();
    let bar = crate::progress::Progress::new("episodes", mine as u64);
    let progress = |index: u64, done: usize, _todo: usize| bar.tick(done as u64, &format!(" (episode {index})"));
    let run = ShardRun { dir: &common.out, total, shard, threads };
    let made = run_shard(&run, manifest, &make, &progress);
    bar.finish();
    let made = made.with_context(|| format!("--out {}", common.out.display()))?;
    say!(
        "{made} episodes made in {:.1} s ({} of shard {}/{} were there already); dataset in {}",
        started.elapsed().as_secs_f64(),
        mine - made,
        shard.0,
        shard.1,
        common.out.display()
    );
    crate::recording::close_stream(streamer, false)
}
