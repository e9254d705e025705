//! `foldsformer plot ...`: the PNG plots in docs/img/ (drawn for the
//! dated runs of docs/HISTORY.md; git history of docs/RESULTS.md shows them).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use foldsformer_record::checkpoint::read_training_record;
use foldsformer_record::plot::{PALETTE, Plot, Series};

#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// Training loss of runs laid end to end (each run's steps follow the
    /// previous run's), smoothed over 50 steps, log scale; validation loss
    /// per epoch as dots.
    Loss {
        /// Run folders of `foldsformer train`, or training records (a run's
        /// checkpoint.json kept without its weights), in order.
        #[arg(long, required = true)]
        run: Vec<PathBuf>,
        /// The PNG file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Mean particle distance per configuration of `eval` reports: x is the
    /// configuration's size index (0..9), one colour per rotation (0, 30,
    /// 45, 60 deg in the palette's order).
    Eval {
        /// A report of `foldsformer eval` (paper configurations).
        #[arg(long)]
        report: PathBuf,
        /// The PNG file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Mean particle distance against rotation (modulo 360 deg; each
    /// rotation's configurations averaged; log scale), one series a report:
    /// the generalisation plot of docs/RESULTS.md.
    Rotation {
        /// LABEL=REPORT: a report of `foldsformer eval` drawn as a line, named LABEL.
        #[arg(long, required = true)]
        report: Vec<String>,
        /// LABEL=REPORT drawn as dots (a reference beside the lines).
        #[arg(long)]
        dots: Vec<String>,
        /// The plot's title.
        #[arg(long, default_value = "Error against rotation")]
        title: String,
        /// The PNG file.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `LABEL=PATH` of `plot rotation`.
fn labelled(flag: &str, text: &str) -> Result<(String, foldsformer_lab::Report)> {
    let (label, path) = text
        .split_once('=')
        .filter(|(l, p)| !l.is_empty() && !p.is_empty())
        .with_context(|| format!("{flag} {text:?}: give LABEL=REPORT.json"))?;
    Ok((label.to_string(), crate::compare_cmd::read_as(flag, std::path::Path::new(path))?))
}

pub fn run(command: PlotCommand) -> Result<()> {
    match command {
        PlotCommand::Loss { run, out } => {
            let mut plot = Plot {
                title: "Training loss".into(),
                x_label: "optimiser step (the runs laid end to end)".into(),
                y_label: "loss (BCE of both heatmaps; log scale)".into(),
                log_y: true,
                ..Plot::default()
            };
            let mut offset = 0.0;
            for (k, dir) in run.iter().enumerate() {
                let state = read_training_record(dir).with_context(|| format!("--run {}", dir.display()))?;
                let losses: Vec<f64> = state.history.iter().map(|r| f64::from(r.loss)).collect();
                let smooth: Vec<(f64, f64)> = (0..losses.len())
                    .map(|i| {
                        let w = &losses[i.saturating_sub(49)..=i];
                        (offset + i as f64 + 1.0, w.iter().sum::<f64>() / w.len() as f64)
                    })
                    .collect();
                let color = PALETTE[k % PALETTE.len()];
                let name =
                    dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
                plot.series.push(Series {
                    label: Some(format!("{name}: training, mean of 50 steps")),
                    points: smooth,
                    color,
                    lines: true,
                });
                let per_epoch = losses.len() as f64 / state.epochs.len().max(1) as f64;
                let val: Vec<(f64, f64)> = state
                    .epochs
                    .iter()
                    .filter_map(|e| e.val_loss.map(|v| (offset + (e.epoch + 1) as f64 * per_epoch, f64::from(v))))
                    .collect();
                let label = (!val.is_empty()).then(|| format!("{name}: validation, each epoch"));
                plot.series.push(Series { label, points: val, color, lines: false });
                say!(
                    "{}: steps {} to {}, loss {:.4} -> {:.4} (smoothed), validation {:?}",
                    dir.display(),
                    offset as u64 + 1,
                    offset as u64 + losses.len() as u64,
                    losses.iter().take(50).sum::<f64>() / losses.len().clamp(1, 50) as f64,
                    losses.iter().rev().take(50).sum::<f64>() / losses.len().clamp(1, 50) as f64,
                    state.epochs.iter().map(|e| e.val_loss).collect::<Vec<_>>()
                );
                offset += losses.len() as f64;
            }
            write(&plot, &out)
        }
        PlotCommand::Rotation { report, dots, title, out } => {
            // Errors span two decades (a few mm to a failed fold's 200): log scale.
            let mut plot = Plot {
                title,
                x_label: "rotation (deg, modulo 360)".into(),
                y_label: "mean particle distance to the demonstrator (mm; log scale)".into(),
                log_y: true,
                ..Plot::default()
            };
            let lines = report.iter().map(|r| (r, true, "--report"));
            for (k, (text, lines, flag)) in lines.chain(dots.iter().map(|r| (r, false, "--dots"))).enumerate() {
                let (label, r) = labelled(flag, text)?;
                let mut points: Vec<(f64, f64)> = foldsformer_lab::by_rotation(&r)
                    .iter()
                    .map(|row| (f64::from(row.rotate_deg.rem_euclid(360.0)), row.mean_mm))
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                let n = report.len();
                // A dotted reference takes the colour of the line it stands beside.
                let color = PALETTE[if lines { k } else { k - n } % PALETTE.len()];
                plot.series.push(Series { label: Some(label), points, color, lines });
            }
            write(&plot, &out)
        }
        PlotCommand::Eval { report, out } => {
            let text = std::fs::read_to_string(&report).with_context(|| format!("--report {}", report.display()))?;
            let r: serde_json::Value =
                serde_json::from_str(&text).with_context(|| format!("--report {}: not JSON", report.display()))?;
            let configs =
                r["configs"].as_array().with_context(|| format!("--report {}: no configs", report.display()))?;
            if configs.len() != 40 {
                bail!(
                    "--report {}: {} configurations; this plot is of the paper's 40",
                    report.display(),
                    configs.len()
                );
            }
            let mut plot = Plot {
                title: format!("{}: {}", r["task"].as_str().unwrap_or("?"), r["policy"].as_str().unwrap_or("?")),
                x_label: "cloth side (particles; a rectangle's long side)".into(),
                y_label: "mean particle distance to the demonstrator (mm)".into(),
                ..Plot::default()
            };
            for (j, deg) in [0, 30, 45, 60].iter().enumerate() {
                // The side of the configuration's cloth (garments: its index).
                let side = |c: &serde_json::Value, i: usize| {
                    let cloth = &c["case"]["cloth"];
                    cloth["n"].as_f64().or_else(|| cloth["nx"].as_f64()).unwrap_or(i as f64)
                };
                let points = (0..10)
                    .map(|i| {
                        let c = &configs[i * 4 + j];
                        (side(c, i), c["mean_mm"].as_f64().unwrap_or(f64::NAN))
                    })
                    .collect();
                plot.series.push(Series {
                    label: Some(format!("rotated {deg} deg")),
                    points,
                    color: PALETTE[j],
                    lines: true,
                });
            }
            write(&plot, &out)
        }
    }
}

fn write(plot: &Plot, out: &std::path::Path) -> Result<()> {
    plot.write_png(out, 640, 400)?;
    if let Some((x0, x1, y0, y1)) = plot.ranges() {
        say!("wrote {}: x {x0} to {x1}, y {y0:.4} to {y1:.4}{}", out.display(), if plot.log_y { " (log)" } else { "" });
    }
    Ok(())
}
