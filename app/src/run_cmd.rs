//! `foldsformer run`: the main job. A trained Foldsformer, prompted by the
//! task's shipped general demonstration, folds a cloth closed loop; each
//! step's action and the final distance to the scripted expert are
//! printed, and the episode is archived.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Args;
use foldsformer_lab::policies::Learned;
use foldsformer_lab::{
    EpisodeConfig, EpisodeObserver, LabError, Observers, Setup, expert_states, run_episode_observed,
};
use foldsformer_record::archive::{ArchiveObserver, RunInfo};
use foldsformer_sim::metrics::{iou, mean_particle_distance_mm};
use foldsformer_sim::{ClothShape, ClothSpec, Task};
use foldsformer_stream::RerunObserver;

/// The shipped model, relative to the working directory.
pub const SHIPPED_MODEL: &str = "demos/model";

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The task.
    #[arg(long)]
    task: Task,
    /// The cloth: square:N, rect:NXxNY (particles per side), tshirt or shorts [default: the task's demonstration cloth].
    #[arg(long)]
    cloth: Option<ClothShape>,
    /// Rotation of the cloth about the vertical axis (deg).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    rotate_deg: f32,
    /// A checkpoint: a run folder of `foldsformer train` [default: demos/model].
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// The general demonstration [default: demos/TASK].
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Seed of anything random in the episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where the place may go: `anywhere` (the paper's: the place heatmap's
    /// maximum) or `on-cloth` (ours: its maximum over the cloth; see
    /// docs/RESULTS.md#limit-place-edge); `anywhere-subpixel` and
    /// `on-cloth-subpixel` then read that peak to a fraction of a pixel.
    #[arg(long, default_value = "anywhere")]
    place: foldsformer_lab::Place,
    /// Which views of the observation the network reads, their heatmaps
    /// averaged: `one` (the paper's), or ours: `tta`, `wide`, `patch`,
    /// `quarter` or `canonical` (as `eval --views`; docs/RESULTS.md#limit-views
    /// and #generalisation).
    #[arg(long, default_value = "one")]
    views: foldsformer_lab::Views,
    #[command(flatten)]
    archive: crate::recording::ArchiveArgs,
    #[command(flatten)]
    rerun: crate::recording::RerunArgs,
}

pub fn run(args: RunArgs) -> Result<()> {
    if !args.rotate_deg.is_finite() {
        bail!("--rotate-deg {}: the rotation must be a finite number of degrees", args.rotate_deg);
    }
    let shape = args.cloth.unwrap_or_else(|| args.task.demo_cloth().shape);
    if !args.task.accepts(&shape) {
        bail!("--cloth {shape}: {} folds {:?} cloths", args.task, args.task.cloth_kind());
    }
    let cloth = ClothSpec::new(shape).rotated(args.rotate_deg);
    let setup = Setup::default();
    if !setup.sees_whole(&cloth)? {
        bail!(
            "--cloth {shape} --rotate-deg {}: the flat cloth does not lie wholly in the camera's view; give a smaller \
             cloth or another rotation (a square of 60 particles fits at any rotation)",
            args.rotate_deg
        );
    }
    let ckpt = args.checkpoint.clone().unwrap_or_else(|| PathBuf::from(SHIPPED_MODEL));
    let (model, files) = foldsformer_record::checkpoint::load_model(&ckpt).with_context(|| {
        format!(
            "--checkpoint {}{}",
            ckpt.display(),
            if args.checkpoint.is_none() {
                " (the shipped model; run from the repository's root, or pass --checkpoint)"
            } else {
                ""
            }
        )
    })?;
    let (demo, demo_dir) = crate::eval_cmd::read_task_demo(args.task, args.demo.as_deref())?;
    let run_id = crate::recording::run_id("run", args.task.name());
    let reading = foldsformer_lab::Reading { place: args.place, views: args.views };
    let name = crate::eval_cmd::learned_name(&ckpt.display().to_string(), &files.state.weights_digest, reading);
    let model = Arc::new(model);
    let mut policy = Learned::new(model.clone(), name.clone());
    policy.set_reading(reading);
    let streamer = args.rerun.open(&run_id)?;
    // What the policy attends to is worth its cost when someone is looking.
    policy.capture_attention = streamer.is_on();
    let interrupt = crate::recording::interrupt_flag()?;
    let archive_path = args.archive.dir(&run_id).map(|d| d.join(format!("{}.mcap", args.task.name())));
    let run_info = RunInfo {
        command: "run".into(),
        task: Some(args.task.name().into()),
        cloth: serde_json::to_string(&cloth)?,
        seed: args.seed,
        policy: name.clone(),
        checkpoint: Some(files.state.weights_digest.clone()),
        program_version: env!("CARGO_PKG_VERSION").into(),
        extra: [("run_id".to_string(), run_id.clone()), ("demonstration".to_string(), demo_dir.display().to_string())]
            .into(),
    };
    let config = EpisodeConfig { cloth: cloth.clone(), seed: args.seed };
    say!(
        "{}: {} on {} rotated {} deg, {:?} network ({} px) from {}{}",
        run_id,
        args.task,
        cloth.shape,
        args.rotate_deg,
        files.state.network.variant,
        files.state.network.img_px,
        ckpt.display(),
        reading.described()
    );
    let (mut expert, expert_frame) = expert_states(args.task, &cloth, &setup)?;
    let mut observers = Observers::default();
    if let Some(path) = &archive_path {
        observers
            .0
            .push(Box::new(ArchiveObserver::new(path, run_info, setup.camera).with_interrupt(interrupt.clone())));
    }
    let title = format!("{run_id}: {} on {} rotated {} deg by {name}", args.task, cloth.shape, args.rotate_deg);
    if let Some(rec) = streamer.recording("", &format!("run {} {} {} deg", args.task, cloth.shape, args.rotate_deg))? {
        observers.0.push(Box::new(RerunObserver::new(rec, setup.camera, args.rerun.config(false), title)));
    }
    observers.expert(&expert);
    let episode = run_episode_observed(args.task, &config, &mut policy, &demo, &setup, &mut observers);
    drop(observers);
    let episode = match episode {
        Err(LabError::Interrupted { steps }) => {
            eprintln!(
                "interrupted after {steps} steps{}",
                archive_path.as_ref().map_or(String::new(), |p| format!("; {} holds them", p.display()))
            );
            crate::recording::close_stream(streamer, true)?;
            std::process::exit(130);
        }
        e => e?,
    };
    for (k, s) in episode.steps.iter().enumerate() {
        say!(
            "step {}: pick ({:.0}, {:.0}) -> place ({:.0}, {:.0}) px, table ({:.3}, {:.3}) -> ({:.3}, {:.3}) m, {}, {:.0} ms",
            k + 1,
            s.pick_px[0],
            s.pick_px[1],
            s.place_px[0],
            s.place_px[1],
            s.action.pick_m[0],
            s.action.pick_m[1],
            s.action.place_m[0],
            s.action.place_m[1],
            s.grasped.map_or("missed the cloth".to_string(), |p| format!("grasped particle {p}")),
            s.diagnostics.policy_ms
        );
    }
    let expert = expert.pop().unwrap_or_default();
    let mean_mm = mean_particle_distance_mm(episode.final_positions(), &expert)?;
    let miou = iou(&episode.final_frame.mask, &expert_frame.mask)?;
    say!("final: mean particle distance to the expert's fold {mean_mm:.2} mm, mask IoU {miou:.3}");
    if let Some(p) = &archive_path {
        say!("archive: {} (open it in Foxglove or Rerun, or `foldsformer inspect {}`)", p.display(), p.display());
    }
    crate::recording::close_stream(streamer, false)
}
