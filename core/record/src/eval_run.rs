//! An evaluation run on disk, as `foldsformer eval --archive DIR --out
//! DIR/report.json` writes it: the report and one archive a configuration
//! (`TASK-KKK.mcap`, K the configuration's index). Opening one reads the
//! report and lists the archives; an episode's archive is read when it is
//! looked at (`EvalRun::episode`). The files may be on disk or provided in
//! memory (`crate::files`: what the user dropped on the window).

use std::path::{Path, PathBuf};

use foldsformer_lab::Report;

use crate::archive::{ArchivedEpisode, read_archive};
use crate::error::RecordError;

/// An opened evaluation run.
#[derive(Debug, Clone)]
pub struct EvalRun {
    /// The folder of its archives.
    pub dir: PathBuf,
    /// Its report's file.
    pub report_path: PathBuf,
    /// The report.
    pub report: Report,
    /// Configuration k's archive, where there is one.
    pub archives: Vec<Option<PathBuf>>,
    /// What was found but left out, for the user (archives of another
    /// task, or of configurations the report does not have).
    pub notes: Vec<String>,
}

/// Opens the run in `dir`: its report is `report` if given, else
/// `dir/report.json`, else the one report of `foldsformer eval` in `dir`.
pub fn open_eval_run(dir: &Path, report: Option<&Path>) -> Result<EvalRun, RecordError> {
    if !crate::files::is_dir(dir) {
        return Err(RecordError::invalid(
            dir,
            "no such folder: give the folder of an evaluation's archives (`eval --archive DIR`)",
        ));
    }
    let entries: Vec<PathBuf> = crate::files::list(dir).map_err(RecordError::io(dir))?;
    let report_path = match report {
        Some(p) => p.to_path_buf(),
        None if entries.contains(&dir.join("report.json")) => dir.join("report.json"),
        None => {
            let mut found: Vec<&PathBuf> = entries
                .iter()
                .filter(|p| p.extension().is_some_and(|e| e == "json") && read_report(p).is_ok())
                .collect();
            found.sort();
            match found.as_slice() {
                [one] => (*one).clone(),
                [] => {
                    return Err(RecordError::invalid(
                        dir,
                        "no report of `foldsformer eval` here (report.json or another .json): evaluate with \
                         `eval --archive DIR --out DIR/report.json`, or name the report (`--report FILE`)",
                    ));
                }
                many => {
                    let names: Vec<String> = many.iter().map(|p| p.display().to_string()).collect();
                    return Err(RecordError::invalid(
                        dir,
                        format!("several reports here ({}): name one (`--report FILE`)", names.join(", ")),
                    ));
                }
            }
        }
    };
    let report = read_report(&report_path)?;
    let task = report.task.name();
    let mut archives = vec![None; report.configs.len()];
    let mut others: Vec<String> = Vec::new();
    let mut beyond = Vec::new();
    let mut mcaps: Vec<&PathBuf> = entries.iter().filter(|p| p.extension().is_some_and(|e| e == "mcap")).collect();
    mcaps.sort();
    for path in mcaps {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let Some((name, index)) = stem.rsplit_once('-') else { continue };
        let Ok(k) = index.parse::<usize>() else { continue };
        if name != task {
            if !others.iter().any(|o| o == name) {
                others.push(name.to_string());
            }
            continue;
        }
        match archives.get_mut(k) {
            Some(slot) => *slot = Some(path.clone()),
            None => beyond.push(k),
        }
    }
    let mut notes = Vec::new();
    if !others.is_empty() {
        notes.push(format!(
            "{} also holds archives of {} (left out: the report is of {task}); keep one evaluation a folder",
            dir.display(),
            others.join(", ")
        ));
    }
    if !beyond.is_empty() {
        notes.push(format!(
            "{} archives of configurations past the report's {} (left out: from another evaluation?)",
            beyond.len(),
            report.configs.len()
        ));
    }
    if archives.iter().all(Option::is_none) {
        notes.push(format!(
            "no archives of {task} in {}: the table and plots only (evaluate with `--archive {}`)",
            dir.display(),
            dir.display()
        ));
    }
    Ok(EvalRun { dir: dir.to_path_buf(), report_path, report, archives, notes })
}

fn read_report(path: &Path) -> Result<Report, RecordError> {
    let text = crate::files::read_to_string(path).map_err(RecordError::io(path))?;
    serde_json::from_str(&text)
        .map_err(|e| RecordError::invalid(path, format!("not a report of `foldsformer eval` ({e})")))
}

impl EvalRun {
    /// Configuration `k`'s archive, read, checked against the report's
    /// configuration (the same cloth, rotation and seed).
    pub fn episode(&self, k: usize) -> Result<ArchivedEpisode, RecordError> {
        let path = self
            .archives
            .get(k)
            .and_then(Option::as_ref)
            .ok_or_else(|| RecordError::invalid(&self.dir, format!("configuration {k} has no archive here")))?;
        let episode = read_archive(path)?;
        let case = &self.report.configs[k].case;
        let spec: Option<foldsformer_sim::ClothSpec> = serde_json::from_str(&episode.run.cloth).ok();
        let same = spec.as_ref().is_some_and(|s| s.shape == case.cloth && s.rotate_deg == case.rotate_deg)
            && episode.run.seed == case.seed;
        if !same {
            return Err(RecordError::invalid(
                path,
                format!(
                    "this archive is of another configuration than the report's {k} ({} rotated {} deg, seed {}): \
                     the folder mixes evaluations",
                    case.cloth, case.rotate_deg, case.seed
                ),
            ));
        }
        if episode.run.policy != self.report.policy {
            return Err(RecordError::invalid(
                path,
                format!(
                    "this archive is of {}, the report of {}: the folder mixes evaluations (keep one a folder)",
                    episode.run.policy, self.report.policy
                ),
            ));
        }
        Ok(episode)
    }
}
