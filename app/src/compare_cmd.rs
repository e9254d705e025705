//! `foldsformer compare`: evaluation reports side by side, by rotation, and
//! paired against the first.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use foldsformer_lab::{Report, by_rotation, paired};

/// Prints each report's Table I row and its mean distance by rotation, then
/// each later report paired with the first over the same configurations.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Reports of `foldsformer eval` (JSON), the reference first.
    #[arg(long, required = true)]
    report: Vec<PathBuf>,
}

fn read(path: &Path) -> Result<Report> {
    let text = std::fs::read_to_string(path).with_context(|| format!("--report {}: cannot read it", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("--report {}: not a report of `foldsformer eval`", path.display()))
}

fn label(path: &Path) -> String {
    path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned())
}

pub fn run(args: CompareArgs) -> Result<()> {
    let reports: Vec<(String, Report)> = args.report.iter().map(|p| Ok((label(p), read(p)?))).collect::<Result<_>>()?;
    let Some((first_label, first)) = reports.first() else { bail!("--report: give at least one report") };
    // Check every pairing before printing anything.
    let pairs = reports[1..]
        .iter()
        .zip(&args.report[1..])
        .map(|((l, r), path)| {
            paired(r, first)
                .with_context(|| format!("--report {} against {}", path.display(), args.report[0].display()))
                .map(|p| (l, p))
        })
        .collect::<Result<Vec<_>>>()?;
    say!("{}", Report::TABLE_HEADER);
    for (l, r) in &reports {
        say!("{}", r.table_row_as(l));
    }
    say!("");
    say!("By rotation (mean mm; symmetric variant in brackets):");
    for (l, r) in &reports {
        let cells: Vec<String> = by_rotation(r)
            .iter()
            .map(|row| format!("{} deg: {:.1} ({:.1})", row.rotate_deg, row.mean_mm, row.symmetric_mm))
            .collect();
        say!("  {l}: {}", cells.join(", "));
    }
    for (l, p) in pairs {
        let se = p.std_error_mm.map_or_else(|| "n/a".to_string(), |s| format!("{s:.2}"));
        say!(
            "Paired, {l} minus {first_label}: {:+.2} mm (standard error {se}) over {} configurations; {l} closer on {}, {first_label} on {}",
            p.mean_mm,
            p.count,
            p.a_better,
            p.b_better
        );
    }
    Ok(())
}
