//! `foldsformer recipe run FILE --out DIR`: runs a recipe's stages in order
//! (the format: `foldsformer_lab::recipe`; docs/TRAINING.md#recipes).
//!
//! Each stage is one or more of the program's own commands (`datagen`,
//! `train`, `average`, `eval`, `compare --candidate`), run in this process
//! with the arguments printed, into `DIR/STAGE/`. A stage that finishes
//! writes `DIR/STAGE/stage.json` (its fingerprint, outputs and commands):
//! rerunning skips it. A stage without one is half-written and runs again,
//! and its commands keep what was finished: `datagen` its whole episodes,
//! `train` its last checkpoint (an exact resume), `eval` its written
//! reports; an average is redone. A finished stage whose definition, or
//! whose inputs' definitions, changed is refused, not silently reused.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use foldsformer_lab::recipe::{Recipe, Resolved, Stage, Wants, policy_ref};
use foldsformer_lab::{Place, Report, Views};
use foldsformer_policy::train::checkpoint::fnv1a;
use foldsformer_record::dataset::write_atomically;
use foldsformer_sim::Task;
use serde::{Deserialize, Serialize};

/// The file a finished stage writes into its folder.
pub const STAGE_FILE: &str = "stage.json";

#[derive(Debug, Subcommand)]
pub enum RecipeCommand {
    /// Runs the recipe's stages in order into --out; run the same command again to resume
    /// (finished stages are skipped, a half-written one is completed).
    Run {
        /// The recipe (TOML; docs/TRAINING.md#recipes).
        file: PathBuf,
        /// The run folder: one folder a stage.
        #[arg(long)]
        out: PathBuf,
    },
    /// Prints the recipe's stages, the commands each runs and which are finished in --out; runs nothing.
    Plan {
        /// The recipe (TOML).
        file: PathBuf,
        /// The run folder it would use.
        #[arg(long)]
        out: PathBuf,
    },
}

/// What a finished stage leaves in `DIR/STAGE/stage.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct StageRecord {
    stage: String,
    kind: String,
    /// Of the stage's definition and its inputs' (stages' fingerprints, folders' checkpoints).
    fingerprint: String,
    /// Outputs, relative to the stage's folder ("" is the folder).
    outputs: Vec<String>,
    /// A selection's choice: the candidate's reference as the recipe writes it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    chosen: Option<String>,
    /// Each checkpoint made and its weights digest.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    digests: Vec<(String, String)>,
    /// Whether those equal the recipe's `expect_digest` (the shipped lineage's), where it gives them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    same_as_shipped: Option<bool>,
    /// The commands it ran (this time; a resumed stage lists the last run's).
    commands: Vec<String>,
    /// Wall time of the run that finished it (s).
    seconds: f64,
    /// When it finished (seconds since 1970).
    finished_unix: u64,
}

pub fn run(command: RecipeCommand) -> Result<()> {
    match command {
        RecipeCommand::Run { file, out } => Runner::open(&file, &out)?.run_all(),
        RecipeCommand::Plan { file, out } => Runner::open(&file, &out)?.plan(),
    }
}

struct Runner {
    recipe: Recipe,
    /// The recipe file's folder: relative folders in it start here.
    base: PathBuf,
    out: PathBuf,
    /// The recipe file's text, copied into the run folder.
    text: String,
}

/// An argument list of the program, to print and to run.
type Argv = Vec<OsString>;

fn argv(parts: &[&dyn AsRef<std::ffi::OsStr>]) -> Argv {
    parts.iter().map(|p| p.as_ref().to_os_string()).collect()
}

/// The command as a shell line.
fn shell(args: &Argv) -> String {
    let quote = |a: &OsString| {
        let s = a.to_string_lossy();
        if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./,:=@".contains(c)) {
            s.into_owned()
        } else {
            format!("'{}'", s.replace('\'', r"'\''"))
        }
    };
    std::iter::once("foldsformer".to_string()).chain(args.iter().map(quote)).collect::<Vec<_>>().join(" ")
}

/// Runs one of the program's commands in this process.
fn execute(args: &Argv) -> Result<()> {
    let parsed =
        crate::Args::try_parse_from(std::iter::once(OsString::from("foldsformer")).chain(args.iter().cloned()))
            .map_err(|e| anyhow::anyhow!("{}", e.render().to_string().trim_end()))?;
    if matches!(parsed.command, crate::Command::Recipe { .. }) {
        bail!("a recipe stage cannot run another recipe");
    }
    crate::execute(parsed.command)
}

fn unix_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs())
}

/// The machine's load averages (1, 5, 15 min) where the system tells them.
fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let v: Vec<f64> = text.split_whitespace().take(3).filter_map(|x| x.parse().ok()).collect();
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
}

/// A run folder's weights digest and whether its training is complete.
fn checkpoint_state(run: &Path) -> Option<(String, bool)> {
    let text = std::fs::read_to_string(run.join(foldsformer_record::checkpoint::STATE_FILE)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let digest = v.get("weights_digest")?.as_str()?.to_string();
    // An average has no training of its own: it is complete as written.
    let complete = v.get("complete").and_then(serde_json::Value::as_bool).unwrap_or(true);
    Some((digest, complete))
}

impl Runner {
    fn open(file: &Path, out: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("{}: cannot read the recipe; give the path of a recipe .toml", file.display()))?;
        let recipe = Recipe::parse(&text, &file.display().to_string())?;
        let base = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
        if out.is_file() {
            bail!("--out {}: is a file; give a folder for the run", out.display());
        }
        let runner = Self { recipe, base, out: out.to_path_buf(), text };
        // Folders named in the recipe must be there before anything runs.
        for (i, stage) in runner.recipe.stages.iter().enumerate() {
            for (field, r, wants) in stage.references() {
                if let Ok(Resolved::Folder(f)) = runner.recipe.resolve(i, r, wants) {
                    let path = runner.at_base(&f);
                    if !path.join(foldsformer_record::checkpoint::STATE_FILE).is_file() {
                        bail!(
                            "{}: stage {:?}, {field} {r:?}: {} holds no checkpoint (paths are relative to the recipe's folder); \
                             name an earlier stage or a run folder",
                            file.display(),
                            stage.name(),
                            path.display()
                        );
                    }
                }
            }
            for configs in stage_configs(stage) {
                if !foldsformer_lab::CASE_SETS.contains(&configs) && !runner.at_base(configs).is_file() {
                    bail!(
                        "{}: stage {:?}: configs {configs:?} is neither paper, validation, pose, pose-validation nor a file beside the recipe",
                        file.display(),
                        stage.name()
                    );
                }
            }
        }
        Ok(runner)
    }

    /// A path the recipe gives, from the recipe's folder (`a/./b` as `a/b`).
    fn at_base(&self, rel: &str) -> PathBuf {
        self.base.join(rel).components().filter(|c| !matches!(c, std::path::Component::CurDir)).collect()
    }

    fn stage_dir(&self, i: usize) -> PathBuf {
        self.out.join(self.recipe.stages[i].name())
    }

    fn record(&self, i: usize) -> Option<StageRecord> {
        let text = std::fs::read_to_string(self.stage_dir(i).join(STAGE_FILE)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// The fingerprint of stage `i`: its definition, the demonstrations'
    /// folder, and what it reads (earlier stages' fingerprints, folders'
    /// checkpoint states, configuration files).
    fn fingerprint(&self, i: usize, done: &[String]) -> Result<String> {
        let stage = &self.recipe.stages[i];
        let mut parts: Vec<Vec<u8>> =
            vec![serde_json::to_vec(stage)?, self.recipe.demos.clone().unwrap_or_default().into_bytes()];
        for (_, r, wants) in stage.references() {
            match self.recipe.resolve(i, r, wants).map_err(anyhow::Error::msg)? {
                Resolved::Stage { index, .. } => parts.push(done[index].clone().into_bytes()),
                Resolved::Builtin(b) => parts.push(b.into_bytes()),
                Resolved::Folder(f) => parts.push(
                    std::fs::read(self.at_base(&f).join(foldsformer_record::checkpoint::STATE_FILE))
                        .unwrap_or_default(),
                ),
            }
        }
        for c in stage_configs(stage) {
            parts.push(std::fs::read(self.at_base(c)).unwrap_or_else(|_| c.as_bytes().to_vec()));
        }
        let refs: Vec<&[u8]> = parts.iter().map(Vec::as_slice).collect();
        Ok(fnv1a(&refs))
    }

    /// The folders a reference of stage `i` names (run or data folders), or a builtin policy's name.
    fn paths(&self, i: usize, r: &str, wants: Wants) -> Result<Vec<PathBuf>> {
        Ok(match self.recipe.resolve(i, r, wants).map_err(anyhow::Error::msg)? {
            Resolved::Builtin(b) => vec![PathBuf::from(b)],
            Resolved::Folder(f) => vec![self.at_base(&f)],
            Resolved::Stage { index, outputs } => {
                if let Stage::Select { .. } = &self.recipe.stages[index] {
                    let rec = self.record(index).with_context(|| {
                        format!("stage {:?} has not chosen yet: run the recipe", self.recipe.stages[index].name())
                    })?;
                    let chosen =
                        rec.chosen.context("a selection's stage.json names no choice: delete its folder and rerun")?;
                    return self.paths(index, &chosen, Wants::Checkpoint);
                }
                let dir = self.stage_dir(index);
                outputs.iter().map(|o| if o.is_empty() { dir.clone() } else { dir.join(o) }).collect()
            }
        })
    }

    /// The policy argument of a reference: `oracle` or a folder.
    fn policy(&self, i: usize, r: &str) -> Result<OsString> {
        Ok(self.paths(i, r, Wants::Policy)?.remove(0).into_os_string())
    }

    fn demo_args(&self, task: Task) -> Argv {
        match &self.recipe.demos {
            Some(d) => argv(&[&"--demo", &self.at_base(d).join(task.name())]),
            None => Vec::new(),
        }
    }

    fn thread_args(&self) -> Argv {
        self.recipe.threads.map_or_else(Vec::new, |t| argv(&[&"--threads", &t.to_string()]))
    }

    fn configs_arg(&self, configs: &str) -> OsString {
        if foldsformer_lab::CASE_SETS.contains(&configs) {
            configs.into()
        } else {
            self.at_base(configs).into_os_string()
        }
    }

    /// The `eval` of one policy, task and reading into `report`.
    #[allow(clippy::too_many_arguments)]
    fn eval_args(
        &self,
        policy: &OsString,
        task: Task,
        configs: &str,
        views: Views,
        place: Place,
        report: &Path,
        archive: Option<&Path>,
    ) -> Argv {
        let mut a =
            argv(&[&"eval", &"--task", &task.name(), &"--policy", policy, &"--configs", &self.configs_arg(configs)]);
        a.extend(argv(&[
            &"--views",
            &views.to_string(),
            &"--place",
            &place.to_string(),
            &"--out",
            &report,
            &"--rerun",
            &"off",
            &"--archive",
        ]));
        a.push(archive.map_or_else(|| "off".into(), |p| p.as_os_str().to_os_string()));
        a.extend(self.demo_args(task));
        a.extend(self.thread_args());
        a
    }

    fn draw_args(sides: &[usize; 2], rotate_deg: &[f64; 2]) -> Argv {
        let (a, b, r) = (sides[0].to_string(), sides[1].to_string(), format!("{},{}", rotate_deg[0], rotate_deg[1]));
        argv(&[&"--min-side", &a, &"--max-side", &b, &"--rotate-deg", &r, &"--rerun", &"off"])
    }

    fn label_args(labels: &foldsformer_sim::Labelling) -> Argv {
        argv(&[&"--labels", &labels.name()])
    }

    /// The commands of stage `i`, for printing (`plan`) and, with `run`, running.
    /// A command whose result is already there is left out.
    fn commands(&self, i: usize) -> Result<Vec<Argv>> {
        let dir = self.stage_dir(i);
        let stage = &self.recipe.stages[i];
        let mut cmds = Vec::new();
        match stage {
            Stage::DatagenRandom { configs, horizon, corner_bias, seed, sides, rotate_deg, .. } => {
                let mut a = argv(&[
                    &"datagen",
                    &"random",
                    &"--configs",
                    &configs.to_string(),
                    &"--horizon",
                    &horizon.to_string(),
                ]);
                a.extend(argv(&[
                    &"--corner-bias",
                    &corner_bias.to_string(),
                    &"--seed",
                    &seed.to_string(),
                    &"--out",
                    &dir,
                ]));
                a.extend(Self::draw_args(sides, rotate_deg));
                a.extend(self.thread_args());
                cmds.push(a);
            }
            Stage::DatagenExpert { tasks, episodes, seed, sides, rotate_deg, labels, .. } => {
                for t in tasks {
                    let mut a =
                        argv(&[&"datagen", &"expert", &"--task", &t.name(), &"--episodes", &episodes.to_string()]);
                    a.extend(argv(&[&"--seed", &seed.to_string(), &"--out", &dir.join(t.name())]));
                    a.extend(Self::draw_args(sides, rotate_deg));
                    a.extend(Self::label_args(labels));
                    a.extend(self.thread_args());
                    cmds.push(a);
                }
            }
            Stage::DatagenOnPolicy {
                tasks, policy, episodes, seed, sides, rotate_deg, labels, place, views, ..
            } => {
                let p = self.policy(i, policy)?;
                for t in tasks {
                    let mut a = argv(&[&"datagen", &"on-policy", &"--task", &t.name(), &"--policy", &p]);
                    a.extend(argv(&[
                        &"--place",
                        &place.to_string(),
                        &"--views",
                        &views.to_string(),
                        &"--episodes",
                        &episodes.to_string(),
                    ]));
                    a.extend(argv(&[&"--seed", &seed.to_string(), &"--out", &dir.join(t.name())]));
                    a.extend(Self::draw_args(sides, rotate_deg));
                    a.extend(Self::label_args(labels));
                    a.extend(self.demo_args(*t));
                    a.extend(self.thread_args());
                    cmds.push(a);
                }
            }
            Stage::Train { data, init, .. } => {
                let mut data_args = Vec::new();
                for d in data {
                    for p in self.paths(i, d, Wants::Data)? {
                        data_args.extend(argv(&[&"--data", &p]));
                    }
                }
                let init = init.as_deref().map(|r| self.policy(i, r)).transpose()?;
                for (out, config) in self.train_runs(i) {
                    let mut a = argv(&[&"train", &"--config", &config, &"--out", &out, &"--rerun", &"off"]);
                    a.extend(data_args.iter().cloned());
                    match checkpoint_state(&out) {
                        Some((_, true)) => continue,
                        Some((_, false)) => a.push("--resume".into()),
                        None => a.extend(init.iter().flat_map(|p| argv(&[&"--init", p]))),
                    }
                    cmds.push(a);
                }
            }
            Stage::Average { checkpoints, shares, .. } => {
                let mut a = argv(&[&"average", &"--out", &dir]);
                let mut all_shares = Vec::new();
                for (k, c) in checkpoints.iter().enumerate() {
                    for p in self.paths(i, c, Wants::Checkpoint)? {
                        a.extend(argv(&[&"--checkpoint", &p]));
                        all_shares.push(shares.get(k).copied().unwrap_or(1.0));
                    }
                }
                if !shares.is_empty() {
                    let s: Vec<String> = all_shares.iter().map(f64::to_string).collect();
                    a.extend(argv(&[&"--shares", &s.join(",")]));
                }
                cmds.push(a);
            }
            Stage::Select { candidates, tasks, configs, views, place, .. } => {
                for c in candidates {
                    let p = self.policy(i, c)?;
                    for v in views {
                        for t in tasks {
                            let report = dir.join(format!("{}-{v}-{t}.json", policy_ref(c).0));
                            if crate::compare_cmd::read_as("a recipe stage's report", &report).is_err() {
                                cmds.push(self.eval_args(&p, *t, configs, *v, *place, &report, None));
                            }
                        }
                    }
                }
            }
            Stage::Eval { policies, tasks, configs, views, place, archive, pair, .. } => {
                for entry in policies {
                    let (label, r) = policy_ref(entry);
                    let p = self.policy(i, r)?;
                    for v in views {
                        for t in tasks {
                            let name = format!("{label}-{v}-{t}");
                            let report = dir.join(format!("{name}.json"));
                            if crate::compare_cmd::read_as("a recipe stage's report", &report).is_err() {
                                let arch = archive.then(|| dir.join(&name));
                                cmds.push(self.eval_args(&p, *t, configs, *v, *place, &report, arch.as_deref()));
                            }
                        }
                    }
                }
                if *pair {
                    let first = policy_ref(&policies[0]).0;
                    for entry in &policies[1..] {
                        let label = policy_ref(entry).0;
                        for v in views {
                            for t in tasks {
                                let a = dir.join(format!("{first}-{v}-{t}.json"));
                                let b = dir.join(format!("{label}-{v}-{t}.json"));
                                cmds.push(argv(&[&"compare", &"--report", &a, &"--report", &b]));
                            }
                        }
                    }
                }
            }
        }
        Ok(cmds)
    }

    /// A training stage's runs: each run folder and its configuration file.
    fn train_runs(&self, i: usize) -> Vec<(PathBuf, PathBuf)> {
        let dir = self.stage_dir(i);
        let stage = &self.recipe.stages[i];
        stage
            .outputs()
            .into_iter()
            .map(|o| {
                if o.is_empty() {
                    (dir.clone(), dir.join("recipe-train.toml"))
                } else {
                    (dir.join(&o), dir.join(format!("recipe-train-{o}.toml")))
                }
            })
            .collect()
    }

    /// Writes each training run's configuration (the stage's, with the run's seed).
    fn write_train_configs(&self, i: usize) -> Result<()> {
        let Stage::Train { seeds, config, .. } = &self.recipe.stages[i] else { return Ok(()) };
        std::fs::create_dir_all(self.stage_dir(i))?;
        for (k, (_, path)) in self.train_runs(i).into_iter().enumerate() {
            let mut c = config.clone();
            if let Some(s) = seeds.get(k) {
                c.seed = *s;
            }
            let text = format!(
                "# Written by `foldsformer recipe run` from stage {:?} of the recipe.\n{}",
                self.recipe.stages[i].name(),
                toml::to_string(&c)?
            );
            if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
                write_atomically(&path, text.as_bytes())?;
            }
        }
        Ok(())
    }

    fn plan(&self) -> Result<()> {
        say!("{}: {}", self.out.display(), self.recipe.about);
        let mut fingerprints = Vec::new();
        for (i, stage) in self.recipe.stages.iter().enumerate() {
            let fp = self.fingerprint(i, &fingerprints)?;
            let status = match self.record(i) {
                Some(r) if r.fingerprint == fp => "finished".to_string(),
                Some(_) => "finished with another definition: `run` refuses it".to_string(),
                None if self.stage_dir(i).exists() => "half-written: `run` completes it".to_string(),
                None => "to run".to_string(),
            };
            say!("stage {} {:?} ({}): {status}", i + 1, stage.name(), stage.kind());
            if !status.starts_with("finished") {
                match self.commands(i) {
                    Ok(cmds) => {
                        for c in cmds {
                            say!("    {}", shell(&c));
                        }
                    }
                    Err(e) => say!("    (its commands depend on earlier stages: {e:#})"),
                }
            }
            fingerprints.push(fp);
        }
        Ok(())
    }

    fn run_all(&self) -> Result<()> {
        // Every fingerprint first, so that a stage finished by another
        // definition is refused before anything is written.
        let mut fingerprints = Vec::new();
        for i in 0..self.recipe.stages.len() {
            fingerprints.push(self.fingerprint(i, &fingerprints)?);
        }
        for (i, stage) in self.recipe.stages.iter().enumerate() {
            if self.record(i).is_some_and(|r| r.fingerprint != fingerprints[i]) {
                bail!(
                    "stage {:?}: {} was made by another definition of it (the recipe, or a stage or file it reads, changed); \
                     run the recipe into another --out, or delete that folder and those of the stages after it",
                    stage.name(),
                    self.stage_dir(i).display()
                );
            }
        }
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("--out {}: cannot create it", self.out.display()))?;
        write_atomically(&self.out.join("recipe.toml"), self.text.as_bytes())?;
        let started = Instant::now();
        let mut ran = Vec::new();
        for (i, stage) in self.recipe.stages.iter().enumerate() {
            if self.record(i).is_some() {
                say!("stage {} {:?} ({}): finished earlier, skipped", i + 1, stage.name(), stage.kind());
                ran.push((stage.name(), "skipped (finished earlier)".to_string()));
            } else {
                let seconds = self.run_stage(i, &fingerprints[i])?;
                ran.push((stage.name(), format!("ran in {seconds:.0} s")));
            }
        }
        say!("recipe finished in {:.0} s: {}", started.elapsed().as_secs_f64(), self.out.display());
        say!("| stage | this run |");
        say!("|---|---|");
        for (name, what) in ran {
            say!("| {name} | {what} |");
        }
        Ok(())
    }

    /// Runs stage `i` to the end and writes its record; returns its seconds.
    fn run_stage(&self, i: usize, fingerprint: &str) -> Result<f64> {
        let stage = &self.recipe.stages[i];
        let dir = self.stage_dir(i);
        let at = || format!("stage {:?} ({})", stage.name(), stage.kind());
        say!("stage {} {:?} ({}): running into {}", i + 1, stage.name(), stage.kind(), dir.display());
        let start = Instant::now();
        if let Stage::Average { .. } = stage {
            // Quick, and `average` refuses a folder that holds a checkpoint: redo it whole.
            if dir.exists() {
                std::fs::remove_dir_all(&dir).with_context(|| format!("{}: cannot clear {}", at(), dir.display()))?;
            }
        }
        std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create {}", at(), dir.display()))?;
        self.write_train_configs(i)?;
        let cmds = self.commands(i).with_context(at)?;
        for c in &cmds {
            say!("[{}] {}", stage.name(), shell(c));
            if c.first().is_some_and(|a| a == "eval") {
                note_load(&dir, c)?;
            }
            execute(c).with_context(|| format!("{}: {}", at(), shell(c)))?;
        }
        let mut record = StageRecord {
            stage: stage.name().to_string(),
            kind: stage.kind().to_string(),
            fingerprint: fingerprint.to_string(),
            outputs: stage.outputs(),
            chosen: None,
            digests: Vec::new(),
            same_as_shipped: None,
            commands: cmds.iter().map(shell).collect(),
            seconds: start.elapsed().as_secs_f64(),
            finished_unix: unix_now(),
        };
        match stage {
            Stage::Train { expect_digest, .. } => {
                let expected: Vec<String> = expect_digest.clone();
                self.digests(i, &mut record, &expected)?;
            }
            Stage::Average { expect_digest, .. } => {
                let expected: Vec<String> = expect_digest.iter().cloned().collect();
                self.digests(i, &mut record, &expected)?;
            }
            Stage::Select { candidates, tasks, views, .. } => {
                let list: Vec<String> = candidates
                    .iter()
                    .map(|c| {
                        views
                            .iter()
                            .map(|v| dir.join(format!("{}-{v}", policy_ref(c).0)).display().to_string())
                            .collect::<Vec<_>>()
                            .join(",")
                    })
                    .collect();
                let best = crate::compare_cmd::candidates(&list, tasks).with_context(at)?;
                say!("[{}] chose {:?}", stage.name(), candidates[best]);
                record.chosen = Some(candidates[best].clone());
            }
            Stage::Eval { policies, tasks, configs, views, place, .. } => {
                self.write_summary(&dir, policies, tasks, configs, views, *place)?;
            }
            _ => {}
        }
        write_atomically(&dir.join(STAGE_FILE), &serde_json::to_vec_pretty(&record)?)?;
        Ok(record.seconds)
    }

    /// Reads the stage's checkpoints' digests into `record` and compares them with `expected`.
    fn digests(&self, i: usize, record: &mut StageRecord, expected: &[String]) -> Result<()> {
        let dir = self.stage_dir(i);
        for o in &record.outputs {
            let run = if o.is_empty() { dir.clone() } else { dir.join(o) };
            let (digest, complete) = checkpoint_state(&run)
                .with_context(|| format!("{} holds no readable checkpoint after its stage ran", run.display()))?;
            if !complete {
                bail!("{}: the training did not complete; run the recipe again to resume it", run.display());
            }
            record.digests.push((o.clone(), digest));
        }
        if expected.iter().any(|e| !e.is_empty()) {
            // "" is a run of the lineage whose weights were not kept.
            let known = || record.digests.iter().zip(expected).filter(|(_, e)| !e.is_empty());
            let same = known().all(|((_, d), e)| d == e);
            for ((o, d), e) in known() {
                let run = if o.is_empty() { record.stage.clone() } else { format!("{}/{o}", record.stage) };
                if d == e {
                    say!("[{run}] weights {d}: the same as the shipped lineage's");
                } else {
                    say!(
                        "[{run}] weights {d}: the shipped lineage's were {e} (another machine or build may differ in the last bits)"
                    );
                }
            }
            record.same_as_shipped = Some(same);
        }
        Ok(())
    }

    /// `summary.jsonl` of an eval stage: one line a report, with the load
    /// the machine carried when it began (its times per step depend on it).
    #[allow(clippy::too_many_arguments)]
    fn write_summary(
        &self,
        dir: &Path,
        policies: &[String],
        tasks: &[Task],
        configs: &str,
        views: &[Views],
        place: Place,
    ) -> Result<()> {
        let loads = read_loads(dir);
        let mut lines = String::new();
        for entry in policies {
            let label = policy_ref(entry).0;
            for v in views {
                for t in tasks {
                    let path = dir.join(format!("{label}-{v}-{t}.json"));
                    let text =
                        std::fs::read_to_string(&path).ok().filter(|t| serde_json::from_str::<Report>(t).is_ok());
                    let text = text.with_context(|| format!("{} is missing after its stage ran", path.display()))?;
                    let load = loads.get(&format!("{label}-{v}-{t}.json")).copied().flatten();
                    let mut line = serde_json::json!({
                        "label": label, "task": t, "views": v, "place": place, "configs": configs,
                        "threads": self.recipe.threads, "load_average_at_start": load,
                    })
                    .to_string();
                    // The report's own figures, copied as written: parsing them
                    // into f64 and printing them again may move the last digit.
                    line.pop();
                    for key in FIGURES {
                        let literal =
                            top_level_literal(&text, key).with_context(|| format!("{}: no {key}", path.display()))?;
                        line.push_str(&format!(",\"{key}\":{literal}"));
                    }
                    line.push_str("}\n");
                    lines.push_str(&line);
                }
            }
        }
        Ok(write_atomically(&dir.join("summary.jsonl"), lines.as_bytes())?)
    }
}

/// The fields of a report an eval stage's summary copies.
const FIGURES: [&str; 7] =
    ["policy", "mean_mm", "std_mm", "symmetric_mean_mm", "miou", "wrinkle_ratio", "policy_ms_per_step"];

/// The JSON literal of `key` in a report as `eval` writes it (pretty, the
/// top-level fields two spaces in, one a line), without its comma.
fn top_level_literal<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let prefix = format!("  \"{key}\": ");
    text.lines().find_map(|l| l.strip_prefix(prefix.as_str())).map(|v| v.trim_end_matches(','))
}

/// The file in an eval stage's folder that keeps each report's load at its start.
const LOADS_FILE: &str = "loads.json";

fn read_loads(dir: &Path) -> std::collections::BTreeMap<String, Option<[f64; 3]>> {
    std::fs::read_to_string(dir.join(LOADS_FILE)).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default()
}

/// Notes the machine's load as the `eval` command `c` starts, under its report's file name.
fn note_load(dir: &Path, c: &Argv) -> Result<()> {
    let Some(out) = c.iter().position(|a| a == "--out").and_then(|k| c.get(k + 1)) else { return Ok(()) };
    let Some(name) = Path::new(out).file_name() else { return Ok(()) };
    let mut loads = read_loads(dir);
    loads.insert(name.to_string_lossy().into_owned(), load_average());
    Ok(write_atomically(&dir.join(LOADS_FILE), &serde_json::to_vec_pretty(&loads)?)?)
}

/// The `configs` an evaluating stage names.
fn stage_configs(stage: &Stage) -> Vec<&str> {
    match stage {
        Stage::Select { configs, .. } | Stage::Eval { configs, .. } => vec![configs.as_str()],
        _ => Vec::new(),
    }
}
