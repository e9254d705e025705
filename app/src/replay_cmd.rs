//! `foldsformer replay FILE.mcap...`: streams episode archives to Rerun.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use foldsformer_record::archive::read_archive;

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Episode archives (.mcap) written by this program; each becomes a recording.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    rerun: crate::recording::RerunArgs,
}

pub fn run(args: ReplayArgs) -> Result<()> {
    if args.rerun.rerun == foldsformer_stream::Target::Off {
        bail!("--rerun off: replay has nothing to do without a Rerun target; use save, spawn, connect or serve");
    }
    // Read them all first: a bad file is refused before anything is written.
    let mut episodes = Vec::with_capacity(args.files.len());
    for f in &args.files {
        let ep = read_archive(f).with_context(|| format!("replaying {}", f.display()))?;
        if let Some(why) = &ep.truncated {
            eprintln!("{}: {why}; replaying its {} completed steps", f.display(), ep.actions.len());
        }
        episodes.push(ep);
    }
    let stem =
        args.files.first().and_then(|f| f.file_stem()).map_or("archive".into(), |s| s.to_string_lossy().into_owned());
    let run_id = crate::recording::run_id("replay", &stem);
    let streamer = args.rerun.open(&run_id)?;
    for (k, (f, ep)) in args.files.iter().zip(&episodes).enumerate() {
        let name = format!(
            "replay of {} ({} {}, {} steps)",
            f.display(),
            ep.run.command,
            ep.run.task.as_deref().unwrap_or("no task"),
            ep.actions.len()
        );
        let part = if args.files.len() > 1 { format!("{k:03}") } else { String::new() };
        if let Some(rec) = streamer.recording(&part, &name)? {
            foldsformer_stream::replay(rec, ep, &format!("{name}; policy {}", ep.run.policy))
                .with_context(|| format!("replaying {}", f.display()))?;
        }
        say!("{}: {} steps replayed", f.display(), ep.actions.len());
    }
    crate::recording::close_stream(streamer, false)
}
