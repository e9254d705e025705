//! `foldsformer compare`: evaluation reports side by side, by rotation, and
//! paired against the first; evaluation archives step by step against the
//! expert's; candidates ranked by their error as a fraction of the first's.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{ArgGroup, Args};
use foldsformer_lab::{OUT_OF_ORDER_MARGIN_MM, Report, by_rotation, by_step, paired, rank};
use foldsformer_record::archive::{ArchivedEpisode, read_archive};
use foldsformer_sim::{PickPlace, Task};

/// Prints each report's Table I row and its mean distance by rotation, then
/// each later report paired with the first over the same configurations.
/// With `--archive` and `--expert`: each step's pick and place against the
/// expert's on the same configuration, and the steps taken out of order.
/// With `--candidate`: each candidate's error on every task and reading as
/// a fraction of the first candidate's, and the one with the lowest mean.
#[derive(Debug, Args)]
/// With `--pose` and `--paper`: each policy's error off the paper's grid
/// against its error on it, by rotation band and size band.
#[command(group(ArgGroup::new("inputs").required(true).multiple(true).args(["report", "archive", "candidate", "pose"])))]
pub struct CompareArgs {
    /// Reports of `foldsformer eval` (JSON), the reference first.
    #[arg(long)]
    report: Vec<PathBuf>,
    /// Archive folders of `foldsformer eval` runs (its `--archive DIR`), each
    /// set step by step against `--expert`'s.
    #[arg(long, requires = "expert")]
    archive: Vec<PathBuf>,
    /// The archive folder of `foldsformer eval --policy oracle` on the same
    /// task and `--configs`.
    #[arg(long, requires = "archive")]
    expert: Option<PathBuf>,
    /// A candidate to rank, the reference first: report prefixes separated
    /// by commas, one per reading (for example
    /// `runs/eval/val-dagger-one,runs/eval/val-dagger-wide`); each stands for
    /// PREFIX-TASK.json of every `--tasks` task.
    #[arg(long)]
    candidate: Vec<String>,
    /// With two `--report`s of evaluations with archives (each report
    /// beside its archives, as `eval --archive DIR --out DIR/report.json`
    /// writes them): streams both runs' episodes of each configuration into
    /// one recording a configuration, under A/ and B/ on one step timeline:
    /// save[:PATH.rrd], spawn, connect[:URL] or serve.
    #[arg(long, requires = "report")]
    rerun: Option<foldsformer_stream::Target>,
    /// Reports on another configuration set (`eval --configs pose`), each
    /// set against the `--paper` report given in the same place.
    #[arg(long, requires = "paper")]
    pose: Vec<PathBuf>,
    /// The same policy and task on the paper's configurations, one for each `--pose`.
    #[arg(long, requires = "pose")]
    paper: Vec<PathBuf>,
    /// The tasks of `--candidate`'s reports, separated by commas.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "double-triangle,double-straight,all-corners-inward,corners-edges-inward",
        requires = "candidate"
    )]
    tasks: Vec<Task>,
}

fn read(path: &Path) -> Result<Report> {
    read_as("--report", path)
}

/// Reads the report at `path`; `flag` names where it was given in errors.
pub(crate) fn read_as(flag: &str, path: &Path) -> Result<Report> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{flag} {}: cannot read it", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{flag} {}: not a report of `foldsformer eval`", path.display()))
}

fn label(path: &Path) -> String {
    path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned())
}

pub fn run(args: CompareArgs) -> Result<()> {
    if !args.report.is_empty() {
        reports(&args.report)?;
    }
    if let Some(target) = &args.rerun {
        stream_pairs(&args.report, target)?;
    }
    if let Some(expert) = &args.expert {
        steps(expert, &args.archive)?;
    }
    if !args.candidate.is_empty() {
        candidates(&args.candidate, &args.tasks)?;
    }
    if !args.pose.is_empty() {
        generalisation(&args.pose, &args.paper)?;
    }
    Ok(())
}

/// `--rerun`: the two runs' episodes of each configuration, one recording a
/// configuration, A's and B's on one step timeline.
fn stream_pairs(reports: &[PathBuf], target: &foldsformer_stream::Target) -> Result<()> {
    let [a, b] = reports else {
        bail!("--rerun: give exactly two --report files (A and B), each beside its episode archives");
    };
    if *target == foldsformer_stream::Target::Off {
        bail!("--rerun off: nothing to stream; use save, spawn, connect or serve");
    }
    let open = |p: &PathBuf| {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        foldsformer_record::eval_run::open_eval_run(dir, Some(p)).with_context(|| format!("--report {}", p.display()))
    };
    let (ra, rb) = (open(a)?, open(b)?);
    paired(&ra.report, &rb.report).with_context(|| format!("--rerun: {} against {}", a.display(), b.display()))?;
    let both: Vec<usize> = (0..ra.archives.len())
        .filter(|&k| ra.archives[k].is_some() && rb.archives.get(k).is_some_and(Option::is_some))
        .collect();
    if both.is_empty() {
        bail!(
            "--rerun: no configuration has an archive in both {} and {}: evaluate with `--archive DIR --out DIR/report.json`",
            ra.dir.display(),
            rb.dir.display()
        );
    }
    let run_id = crate::recording::run_id("compare", ra.report.task.name());
    let streamer = crate::recording::open_stream(target, &run_id)?;
    for &k in &both {
        let (ea, eb) = (ra.episode(k)?, rb.episode(k)?);
        let c = &ra.report.configs[k];
        let name = format!("{} configuration {k}: {} rotated {} deg", ra.report.task, c.case.cloth, c.case.rotate_deg);
        if let Some(rec) = streamer.recording(&format!("{k:03}"), &name)? {
            foldsformer_stream::replay_pair(rec, &ea, &eb, &name)
                .with_context(|| format!("streaming configuration {k}"))?;
        }
    }
    say!("{} configurations streamed, A and B on one step timeline each", both.len());
    crate::recording::close_stream(streamer, false)
}

/// Prints one row a `--pose` report: its mean against its `--paper`
/// report's, the worst 45 deg rotation band, the size bands.
fn generalisation(pose: &[PathBuf], paper: &[PathBuf]) -> Result<()> {
    if pose.len() != paper.len() {
        bail!(
            "--pose and --paper: {} and {} reports; give one --paper report for each --pose",
            pose.len(),
            paper.len()
        );
    }
    let mut rows = Vec::new();
    for (p, q) in pose.iter().zip(paper) {
        let (a, b) = (read_as("--pose", p)?, read_as("--paper", q)?);
        let g = foldsformer_lab::generalisation(&a, &b)
            .with_context(|| format!("--pose {} against --paper {}", p.display(), q.display()))?;
        rows.push((a, g));
    }
    // Every row's size bands, in order (a garment's "one size" among them).
    let mut sizes: Vec<String> = Vec::new();
    for (_, g) in &rows {
        for b in &g.size_bands {
            if !sizes.contains(&b.label) {
                sizes.push(b.label.clone());
            }
        }
    }
    say!("Mean particle distance (mm) on the other set, and as a fraction of the paper's configurations':");
    say!(
        "| policy | task | paper | other set | / paper | worst 45 deg band / paper | {} | other set, symmetric |",
        sizes.join(" | ")
    );
    say!("|---|---|---|---|---|---|{}---|", "---|".repeat(sizes.len()));
    for (report, g) in &rows {
        let (band, worst) = g.worst_rotation_band().map_or(("-".to_string(), f64::NAN), |(b, x)| (b.label.clone(), x));
        let size_cells: Vec<String> = sizes
            .iter()
            .map(|l| g.size_bands.iter().find(|b| &b.label == l).map_or("-".into(), |b| format!("{:.2}", b.mean_mm)))
            .collect();
        say!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {worst:.2} ({band}) | {} | {:.2} |",
            report.policy,
            report.task,
            g.paper_mm,
            g.pose_mm,
            g.ratio(),
            size_cells.join(" | "),
            g.pose_symmetric_mm
        );
    }
    for (report, g) in &rows {
        let cells: Vec<String> = g
            .rotation_bands
            .iter()
            .map(|b| format!("{} {:.2} ({:.2})", b.label, b.mean_mm, b.mean_mm / g.paper_mm))
            .collect();
        say!("{} {}: by rotation band, mm (/ paper): {}", report.policy, report.task, cells.join(", "));
    }
    Ok(())
}

/// The report files a `--candidate` stands for: each prefix's, task by task.
fn candidate_paths(candidate: &str, tasks: &[Task]) -> Result<Vec<PathBuf>> {
    let prefixes: Vec<&str> = candidate.split(',').filter(|p| !p.is_empty()).collect();
    if prefixes.is_empty() {
        bail!("--candidate {candidate:?}: no report prefixes in it; give PREFIX[,PREFIX...]");
    }
    Ok(prefixes
        .iter()
        .flat_map(|prefix| tasks.iter().map(move |t| PathBuf::from(format!("{prefix}-{t}.json"))))
        .collect())
}

/// Ranks the candidates, prints the table and returns the chosen one's index.
pub(crate) fn candidates(list: &[String], tasks: &[Task]) -> Result<usize> {
    if list.len() < 2 {
        bail!("--candidate: give at least two, the reference first");
    }
    let paths = list.iter().map(|c| candidate_paths(c, tasks)).collect::<Result<Vec<_>>>()?;
    let reference = &paths[0];
    if let Some((c, p)) = list.iter().zip(&paths).find(|(_, p)| p.len() != reference.len()) {
        bail!(
            "--candidate {c:?}: {} prefixes, the reference {:?} has {}; give one prefix per reading, in the reference's order",
            p.len() / tasks.len(),
            list[0],
            reference.len() / tasks.len()
        );
    }
    if let Some(p) = paths.iter().flatten().find(|p| !p.is_file()) {
        bail!("--candidate: {} is not there; run that evaluation first, or fix the prefix or --tasks", p.display());
    }
    let sets = paths
        .iter()
        .map(|ps| ps.iter().map(|p| read_as("--candidate", p)).collect::<Result<Vec<_>>>())
        .collect::<Result<Vec<_>>>()?;
    // Check every report against the reference's, naming both files.
    for ((c, ps), reports) in list.iter().zip(&paths).zip(&sets).skip(1) {
        for ((p, r), (q, base)) in ps.iter().zip(reports).zip(reference.iter().zip(&sets[0])) {
            paired(r, base).with_context(|| format!("--candidate {}: against {}", p.display(), q.display()))?;
        }
        // The same readings as the reference in another order would divide
        // one reading by another.
        let key = |r: &Report| r.reading.map(|x| (x.place.to_string(), x.views.to_string()));
        let mut mine: Vec<_> = reports.iter().map(key).collect();
        let theirs: Vec<_> = sets[0].iter().map(key).collect();
        if mine != theirs {
            let mut sorted = theirs.clone();
            sorted.sort_unstable();
            mine.sort_unstable();
            if mine == sorted {
                bail!(
                    "--candidate {c:?}: its reports are read in another order than the reference's {:?}; give its prefixes in the reference's order",
                    list[0]
                );
            }
        }
    }
    let (ranked, best) = rank(&sets[0], &sets).with_context(|| format!("--candidate, against {:?}", list[0]))?;
    let columns: Vec<String> = reference.iter().map(|p| label(p)).collect();
    say!(
        "Each report's mean (mm) and, in brackets, as a fraction of {}'s; the lowest mean fraction is named below:",
        list[0]
    );
    say!("| candidate | {} | mean fraction |", columns.join(" | "));
    say!("|---|{}---|", "---|".repeat(columns.len()));
    for (c, r) in list.iter().zip(&ranked) {
        let cells: Vec<String> = r.mean_mm.iter().zip(&r.fraction).map(|(m, f)| format!("{m:.2} ({f:.3})")).collect();
        say!("| {c} | {} | {:.3} |", cells.join(" | "), r.mean_fraction);
    }
    say!("Lowest mean fraction: {} ({:.3})", list[best], ranked[best].mean_fraction);
    Ok(best)
}

fn reports(paths: &[PathBuf]) -> Result<()> {
    let reports: Vec<(String, Report)> = paths.iter().map(|p| Ok((label(p), read(p)?))).collect::<Result<_>>()?;
    let Some((first_label, first)) = reports.first() else { bail!("--report: give at least one report") };
    // Check every pairing before printing anything.
    let pairs = reports[1..]
        .iter()
        .zip(&paths[1..])
        .map(|((l, r), path)| {
            paired(r, first)
                .with_context(|| format!("--report {} against {}", path.display(), paths[0].display()))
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

/// The episode archives (`*.mcap`) of a folder, by file name.
fn archives(flag: &str, dir: &Path) -> Result<Vec<(String, ArchivedEpisode)>> {
    let entries = std::fs::read_dir(dir).with_context(|| {
        format!("{flag} {}: cannot read the folder; give the --archive folder of an eval run", dir.display())
    })?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    names.sort();
    if names.is_empty() {
        bail!("{flag} {}: no .mcap files in it; give the --archive folder of an eval run", dir.display());
    }
    names
        .into_iter()
        .map(|n| {
            let path = dir.join(&n);
            let ep = read_archive(&path).with_context(|| format!("{flag} {}", path.display()))?;
            if let Some(why) = &ep.truncated {
                bail!("{flag} {}: {why}; rerun the evaluation that wrote it", path.display());
            }
            Ok((n, ep))
        })
        .collect()
}

fn actions(ep: &ArchivedEpisode) -> Vec<PickPlace> {
    ep.actions.iter().map(|a| a.action).collect()
}

fn steps(expert_dir: &Path, dirs: &[PathBuf]) -> Result<()> {
    let expert = archives("--expert", expert_dir)?;
    let task = &expert[0].1.run.task;
    if let Some((name, x)) = expert.iter().find(|(_, x)| &x.run.task != task) {
        bail!(
            "--expert {}: holds episodes of more than one task ({name} is {}, {} is {}); give the --archive folder of one eval run",
            expert_dir.display(),
            x.run.task.as_deref().unwrap_or("no task"),
            expert[0].0,
            task.as_deref().unwrap_or("no task")
        );
    }
    let expert_actions: Vec<_> = expert.iter().map(|(_, x)| actions(x)).collect();
    // Read and match every folder before printing anything.
    let mut tables = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let mut by_name: std::collections::BTreeMap<String, ArchivedEpisode> =
            archives("--archive", dir)?.into_iter().collect();
        let mut policy = Vec::with_capacity(expert.len());
        for (name, x) in &expert {
            let Some(ep) = by_name.remove(name) else {
                bail!(
                    "--archive {}: has no {name}, which --expert {} has; give archives of eval runs on the same task and --configs",
                    dir.display(),
                    expert_dir.display()
                )
            };
            if ep.run.task != x.run.task || ep.run.cloth != x.run.cloth {
                bail!(
                    "--archive {}: {name} is {} on {}, the expert's is {} on {}; give archives of eval runs on the same task and --configs",
                    dir.display(),
                    ep.run.task.as_deref().unwrap_or("no task"),
                    ep.run.cloth,
                    x.run.task.as_deref().unwrap_or("no task"),
                    x.run.cloth
                );
            }
            policy.push(actions(&ep));
        }
        let c = by_step(&policy, &expert_actions).with_context(|| format!("--archive {}", dir.display()))?;
        tables.push((label(dir), c));
    }
    let who = &expert[0].1.run.policy;
    say!(
        "Step by step against {who} ({}): distance of each step's pick and place to the expert's on the same configuration (mm, median / mean); out of order: the pick at most half as far, and {OUT_OF_ORDER_MARGIN_MM} mm or more nearer, to the expert's pick of another step; place pull: the place's mean lean toward the mean of the expert's places at the other steps (mm, + toward it)",
        expert_dir.display()
    );
    say!("| archive | step | episodes | pick (mm) | place (mm) | out of order | place pull (mm) |");
    say!("|---|---|---|---|---|---|---|");
    for (l, c) in &tables {
        for r in &c.rows {
            // `+ 0.0` turns a negative zero into a positive one.
            let pull = r.place_pull_mm.map_or_else(|| "n/a".to_string(), |m| format!("{:+.1}", m + 0.0));
            say!(
                "| {l} | {} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {} | {pull} |",
                r.step + 1,
                r.episodes,
                r.pick_mm.0,
                r.pick_mm.1,
                r.place_mm.0,
                r.place_mm.1,
                r.out_of_order
            );
        }
    }
    for (l, c) in &tables {
        let cells: Vec<String> = c
            .out_of_order
            .iter()
            .map(|o| {
                format!(
                    "{} step {} (the expert's step {}: {:.0} mm from it, {:.0} from its own)",
                    expert[o.episode].0.trim_end_matches(".mcap"),
                    o.step + 1,
                    o.expert_step + 1,
                    o.other_mm,
                    o.own_mm
                )
            })
            .collect();
        say!("Out of order in {l}: {}", if cells.is_empty() { "none".to_string() } else { cells.join("; ") });
    }
    Ok(())
}
