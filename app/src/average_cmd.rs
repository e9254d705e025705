//! `foldsformer average --checkpoint RUN --checkpoint RUN ... --out RUN`:
//! one checkpoint whose weights are the mean of several of one network
//! (a model soup; `foldsformer_record::checkpoint::write_average`).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use foldsformer_record::checkpoint::write_average;

#[derive(Debug, Args)]
pub struct AverageArgs {
    /// A run folder of `foldsformer train` (or another average); at least two, all of one network.
    #[arg(long = "checkpoint", required = true)]
    checkpoints: Vec<PathBuf>,
    /// Each checkpoint's share of the mean, in the order given, comma separated (default: equal shares).
    #[arg(long, value_delimiter = ',')]
    shares: Vec<f64>,
    /// The new run folder (must not hold a checkpoint yet).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: AverageArgs) -> Result<()> {
    if args.checkpoints.len() < 2 {
        bail!("--checkpoint: averaging needs at least two checkpoints, got {}", args.checkpoints.len());
    }
    let shares = if args.shares.is_empty() { vec![1.0; args.checkpoints.len()] } else { args.shares };
    if shares.len() != args.checkpoints.len() {
        bail!(
            "--shares: {} shares for {} checkpoints: give one share per --checkpoint, in the same order",
            shares.len(),
            args.checkpoints.len()
        );
    }
    if let Some((p, s)) = args.checkpoints.iter().zip(&shares).find(|(_, s)| !(s.is_finite() && **s > 0.0)) {
        bail!("--shares: {s} for {} is not a positive number: give each checkpoint a share above 0", p.display());
    }
    // Folders that exist, as the file system names them (`a/../a` is `a`).
    let same = |a: &PathBuf, b: &PathBuf| matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
    for (i, p) in args.checkpoints.iter().enumerate() {
        if same(p, &args.out) {
            bail!("--out {} is also a --checkpoint: write the average to a new folder", args.out.display());
        }
        if let Some(q) = args.checkpoints[..i].iter().find(|q| same(q, p)) {
            bail!(
                "--checkpoint {} is given twice (also as {}): name each checkpoint once, and weigh them with --shares",
                p.display(),
                q.display()
            );
        }
    }
    let sources: Vec<(PathBuf, f64)> = args.checkpoints.into_iter().zip(shares).collect();
    let state = write_average(&args.out, &sources)?;
    for a in &state.averaged_from {
        say!("{} ({}): share {:.3}", a.checkpoint, a.weights_digest, a.share);
    }
    say!(
        "wrote {} ({:?} network, weights {}): use it as --policy, --checkpoint or --init",
        args.out.display(),
        state.network.variant,
        state.weights_digest
    );
    Ok(())
}
