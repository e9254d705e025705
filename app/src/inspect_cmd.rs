//! `foldsformer inspect FILE.mcap`: an archive's channels, message counts
//! and configuration.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use foldsformer_record::archive::{RUN_METADATA, inspect, read_archive};

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// An MCAP file (ours, or any other).
    file: PathBuf,
}

pub fn run(args: InspectArgs) -> Result<()> {
    let i = inspect(&args.file)?;
    let size = std::fs::metadata(&args.file).map_or(0, |m| m.len());
    say!("{}: {size} bytes", args.file.display());
    for (name, map) in &i.metadata {
        say!("metadata {name}:");
        for (k, v) in map {
            say!("  {k} = {v}");
        }
    }
    say!("| topic | schema | encoding | messages |");
    say!("|---|---|---|---|");
    for (topic, (schema, encoding, n)) in &i.channels {
        say!("| {topic} | {schema} | {encoding} | {n} |");
    }
    if let Some((a, b)) = i.time_range_ns {
        say!("log time {:.3} s to {:.3} s", a as f64 * 1e-9, b as f64 * 1e-9);
    }
    if i.metadata.contains_key(RUN_METADATA) {
        let ep = read_archive(&args.file)?;
        say!("episode: {} completed steps, {} observations", ep.actions.len(), ep.observations.len());
    }
    if let Some(why) = &i.truncated {
        say!("incomplete: {why}; the counts above are of what could be read");
    }
    Ok(())
}
