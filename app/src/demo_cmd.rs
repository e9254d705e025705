//! `foldsformer demo ...`: general demonstrations.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;
use foldsformer_lab::Setup;
use foldsformer_sim::Task;
use foldsformer_stream::RerunObserver;

#[derive(Debug, Subcommand)]
pub enum DemoCommand {
    /// Records a task's scripted demonstrator on the demonstration cloth of
    /// SPEC section 10 and archives it (MCAP) as demo.mcap in the output
    /// folder (or to the .mcap file given).
    Make {
        /// The task: double-triangle, double-straight, all-corners-inward,
        /// corners-edges-inward, tshirt-fold or shorts-fold.
        #[arg(long)]
        task: Task,
        /// Output folder, for example demos/double-triangle.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        rerun: crate::recording::RerunArgs,
    },
}

pub fn run(command: DemoCommand) -> Result<()> {
    match command {
        DemoCommand::Make { task, out, rerun } => {
            let setup = Setup::default();
            let run_id = crate::recording::run_id("demo", task.name());
            let streamer = rerun.open(&run_id)?;
            let cloth = task.demo_cloth();
            let name = format!("demonstration of {task} on {}", cloth.shape);
            let made = match streamer.recording("", &name)? {
                Some(rec) => {
                    let mut obs =
                        RerunObserver::new(rec, setup.camera, rerun.config(false), format!("{run_id}: {name}"));
                    foldsformer_record::make_demo_observed(&out, task, &cloth, &setup, &mut obs)
                }
                None => foldsformer_record::make_demo(&out, task, &cloth, &setup),
            };
            let (demo, file) = made.with_context(|| format!("writing the demonstration to {}", out.display()))?;
            say!("wrote {} ({} steps, {} frames) to {}", task, task.steps(), demo.frames_m.len(), file.display());
            crate::recording::close_stream(streamer, false)
        }
    }
}
