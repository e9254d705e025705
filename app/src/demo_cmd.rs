//! `foldsformer demo ...`: general demonstrations.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;
use foldsformer_lab::Setup;
use foldsformer_sim::Task;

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
    },
}

pub fn run(command: DemoCommand) -> Result<()> {
    match command {
        DemoCommand::Make { task, out } => {
            let setup = Setup::default();
            let (demo, file) = foldsformer_record::make_demo(&out, task, &task.demo_cloth(), &setup)
                .with_context(|| format!("writing the demonstration to {}", out.display()))?;
            say!("wrote {} ({} steps, {} frames) to {}", task, task.steps(), demo.frames_m.len(), file.display());
            Ok(())
        }
    }
}
