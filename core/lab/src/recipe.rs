//! Recipes: the whole lineage of a model (its data, training stages,
//! on-policy rounds, seeds, averages, the choice on held-out configurations
//! and the final evaluation) as one data file of stages run in order
//! (`foldsformer recipe run`; docs/TRAINING.md#recipes).
//!
//! This module is the format: parsing, checking that every reference names
//! an earlier stage, what each stage's outputs are called, and the
//! fingerprint that tells a finished stage from one whose definition
//! changed. Running the stages (files, commands) is the binary's.

use foldsformer_policy::train::TrainConfig;
use foldsformer_sim::{Labelling, Task};
use serde::{Deserialize, Serialize};

use crate::{LabError, Place, Views};

/// The policies that need no checkpoint, by the names `eval` takes.
pub const BUILTIN_POLICIES: [&str; 3] = ["oracle", "random-corner", "replay"];

/// A recipe file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// What the recipe makes, in a sentence.
    pub about: String,
    /// The folder of the general demonstrations (`DEMOS/TASK/demo.mcap`),
    /// relative to the recipe file [default: `demos` in the working
    /// directory, as every command].
    #[serde(default)]
    pub demos: Option<String>,
    /// Worker threads of data generation and evaluation [default: the
    /// machine's cores]; results do not depend on it. Training's threads
    /// are its configuration's.
    #[serde(default)]
    pub threads: Option<usize>,
    /// The stages, run in this order.
    #[serde(rename = "stage")]
    pub stages: Vec<Stage>,
}

fn default_sides() -> [usize; 2] {
    [50, 59]
}
fn default_rotate() -> [f64; 2] {
    [-45.0, 45.0]
}
fn default_horizon() -> usize {
    8
}
fn default_corner_bias() -> f64 {
    0.8
}
fn default_one() -> Vec<Views> {
    vec![Views::One]
}
fn default_paper() -> String {
    "paper".into()
}
fn default_validation() -> String {
    "validation".into()
}
/// The four folding tasks of the paper.
pub fn paper_tasks() -> Vec<Task> {
    vec![Task::DoubleTriangle, Task::DoubleStraight, Task::AllCornersInward, Task::CornersEdgesInward]
}

/// One stage. Every stage writes into `OUT/NAME/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Stage {
    /// `datagen random`: corner-biased random pick-and-places (pre-training
    /// data). Output: the dataset folder `OUT/NAME`.
    DatagenRandom {
        /// The stage's name: its folder, and how later stages refer to it.
        name: String,
        /// Trajectories.
        configs: u64,
        /// Actions per trajectory [default 8].
        #[serde(default = "default_horizon")]
        horizon: usize,
        /// Probability that a pick is a corner [default 0.8].
        #[serde(default = "default_corner_bias")]
        corner_bias: f64,
        /// Seed of the whole stage.
        seed: u64,
        /// Smallest and largest cloth side (particles) [default: 50, 59].
        #[serde(default = "default_sides")]
        sides: [usize; 2],
        /// Initial rotations drawn from U(MIN, MAX) (deg) [default: -45, 45, the paper's].
        #[serde(default = "default_rotate")]
        rotate_deg: [f64; 2],
    },
    /// `datagen expert`: the demonstrator's trajectories. Outputs: one
    /// dataset folder a task, `OUT/NAME/TASK`.
    DatagenExpert {
        /// The stage's name.
        name: String,
        /// Tasks [default: the paper's four].
        #[serde(default = "paper_tasks")]
        tasks: Vec<Task>,
        /// Trajectories a task.
        episodes: u64,
        /// Seed (the same for every task).
        seed: u64,
        /// Smallest and largest cloth side (particles) [default: 50, 59].
        #[serde(default = "default_sides")]
        sides: [usize; 2],
        /// Initial rotations drawn from U(MIN, MAX) (deg) [default: -45, 45, the paper's].
        #[serde(default = "default_rotate")]
        rotate_deg: [f64; 2],
        /// Whose corners the demonstrator acts on: pose-canonical (the
        /// default) or particles, the shipped lineage's (`datagen --labels`).
        #[serde(default)]
        labels: Labelling,
    },
    /// `datagen on-policy`: a policy's own folds labelled by the
    /// demonstrator (DAgger). Outputs: `OUT/NAME/TASK`.
    DatagenOnPolicy {
        /// The stage's name.
        name: String,
        /// Tasks [default: the paper's four].
        #[serde(default = "paper_tasks")]
        tasks: Vec<Task>,
        /// The acting policy: an earlier stage's checkpoint (or a folder).
        policy: String,
        /// Trajectories a task.
        episodes: u64,
        /// Seed (the same for every task).
        seed: u64,
        /// Smallest and largest cloth side (particles) [default: 50, 59].
        #[serde(default = "default_sides")]
        sides: [usize; 2],
        /// Initial rotations drawn from U(MIN, MAX) (deg) [default: -45, 45, the paper's].
        #[serde(default = "default_rotate")]
        rotate_deg: [f64; 2],
        /// Whose corners the demonstrator acts on: pose-canonical (the
        /// default) or particles, the shipped lineage's (`datagen --labels`).
        #[serde(default)]
        labels: Labelling,
        /// How its place is read (as `eval --place`) [default: anywhere].
        #[serde(default)]
        place: Place,
        /// Which views it reads (as `eval --views`) [default: one].
        #[serde(default)]
        views: Views,
    },
    /// `train`: trains the configuration on the data, from `init` or from
    /// the seed. Output: the run folder `OUT/NAME`, or with `seeds` one a
    /// seed, `OUT/NAME/seed-K`.
    Train {
        /// The stage's name.
        name: String,
        /// The data: earlier data stages (all their folders, in order) or
        /// one folder of one (`STAGE/TASK`). The order is part of the
        /// data's fingerprint.
        data: Vec<String>,
        /// Start from this checkpoint's weights (an earlier stage, or a folder).
        #[serde(default)]
        init: Option<String>,
        /// Train once a seed, each overriding `config.seed` [default: once, with it].
        #[serde(default)]
        seeds: Vec<u64>,
        /// Each run's weights digest in the shipped lineage, in the order of
        /// `seeds` (or one): a rebuild is told whether it made the same weights.
        #[serde(default)]
        expect_digest: Vec<String>,
        /// The training configuration (docs/TRAINING.md), inline.
        config: TrainConfig,
    },
    /// `average`: the mean of checkpoints' weights (a model soup). Output:
    /// the run folder `OUT/NAME`.
    Average {
        /// The stage's name.
        name: String,
        /// The checkpoints: earlier stages (every run of a seeded stage) or
        /// one run (`STAGE/seed-K`).
        checkpoints: Vec<String>,
        /// Each checkpoint's share [default: equal].
        #[serde(default)]
        shares: Vec<f64>,
        /// The average's weights digest in the shipped lineage.
        #[serde(default)]
        expect_digest: Option<String>,
    },
    /// Chooses among candidates on held-out configurations: each is
    /// evaluated on every task and reading, ranked by its mean error as a
    /// fraction of the first's (`compare --candidate`), and the lowest is
    /// chosen. Output: the chosen checkpoint, which later stages name by
    /// this stage's name; reports in `OUT/NAME/`.
    Select {
        /// The stage's name.
        name: String,
        /// The candidates, the reference first: checkpoints of earlier stages (or folders).
        candidates: Vec<String>,
        /// Tasks [default: the paper's four].
        #[serde(default = "paper_tasks")]
        tasks: Vec<Task>,
        /// `validation` (held out; the default), `paper`, or a JSON file of
        /// configurations relative to the recipe.
        #[serde(default = "default_validation")]
        configs: String,
        /// The readings of each candidate, in order (as `eval --views`) [default: one].
        #[serde(default = "default_one")]
        views: Vec<Views>,
        /// How places are read (as `eval --place`) [default: anywhere].
        #[serde(default)]
        place: Place,
    },
    /// `eval`: the paper's protocol for each policy, task and reading.
    /// Outputs: `OUT/NAME/LABEL-VIEWS-TASK.json` and `OUT/NAME/summary.jsonl`.
    Eval {
        /// The stage's name.
        name: String,
        /// The policies: `LABEL=REF` or `REF`, where REF is an earlier stage,
        /// a folder relative to the recipe, or oracle, replay, random-corner.
        policies: Vec<String>,
        /// Tasks [default: the paper's four].
        #[serde(default = "paper_tasks")]
        tasks: Vec<Task>,
        /// `paper` (the default), `validation`, or a JSON file relative to the recipe.
        #[serde(default = "default_paper")]
        configs: String,
        /// The readings, each a report (as `eval --views`) [default: one].
        #[serde(default = "default_one")]
        views: Vec<Views>,
        /// How places are read (as `eval --place`) [default: anywhere].
        #[serde(default)]
        place: Place,
        /// Keep every episode's MCAP archive in `OUT/NAME/LABEL-VIEWS-TASK/`.
        #[serde(default)]
        archive: bool,
        /// Pair each later policy with the first on every task and reading
        /// (`compare --report`).
        #[serde(default)]
        pair: bool,
    },
}

impl Stage {
    /// The stage's name.
    pub fn name(&self) -> &str {
        match self {
            Stage::DatagenRandom { name, .. }
            | Stage::DatagenExpert { name, .. }
            | Stage::DatagenOnPolicy { name, .. }
            | Stage::Train { name, .. }
            | Stage::Average { name, .. }
            | Stage::Select { name, .. }
            | Stage::Eval { name, .. } => name,
        }
    }

    /// The stage's kind, as the file writes it.
    pub fn kind(&self) -> &'static str {
        match self {
            Stage::DatagenRandom { .. } => "datagen-random",
            Stage::DatagenExpert { .. } => "datagen-expert",
            Stage::DatagenOnPolicy { .. } => "datagen-on-policy",
            Stage::Train { .. } => "train",
            Stage::Average { .. } => "average",
            Stage::Select { .. } => "select",
            Stage::Eval { .. } => "eval",
        }
    }

    /// What the stage makes, as paths relative to `OUT/NAME` ("" is the
    /// folder itself): datasets for data stages, run folders for training
    /// and averages; none for selections and evaluations.
    pub fn outputs(&self) -> Vec<String> {
        match self {
            Stage::DatagenRandom { .. } | Stage::Average { .. } => vec![String::new()],
            Stage::DatagenExpert { tasks, .. } | Stage::DatagenOnPolicy { tasks, .. } => {
                tasks.iter().map(Task::to_string).collect()
            }
            Stage::Train { seeds, .. } if seeds.is_empty() => vec![String::new()],
            Stage::Train { seeds, .. } => seeds.iter().map(|s| format!("seed-{s}")).collect(),
            Stage::Select { .. } | Stage::Eval { .. } => Vec::new(),
        }
    }

    /// Whether the stage's outputs are datasets (`data` may name them).
    pub fn makes_data(&self) -> bool {
        matches!(self, Stage::DatagenRandom { .. } | Stage::DatagenExpert { .. } | Stage::DatagenOnPolicy { .. })
    }

    /// Whether the stage's outputs are checkpoints (a policy, `init` or
    /// `checkpoints` may name them). A selection's output is the checkpoint it chose.
    pub fn makes_checkpoints(&self) -> bool {
        matches!(self, Stage::Train { .. } | Stage::Average { .. } | Stage::Select { .. })
    }

    /// Every reference the stage makes to another stage or a folder, with
    /// the field it is in and what it must be.
    pub fn references(&self) -> Vec<(&'static str, &str, Wants)> {
        let mut refs = Vec::new();
        match self {
            Stage::DatagenRandom { .. } | Stage::DatagenExpert { .. } => {}
            Stage::DatagenOnPolicy { policy, .. } => refs.push(("policy", policy.as_str(), Wants::Policy)),
            Stage::Train { data, init, .. } => {
                refs.extend(data.iter().map(|d| ("data", d.as_str(), Wants::Data)));
                refs.extend(init.iter().map(|i| ("init", i.as_str(), Wants::Checkpoint)));
            }
            Stage::Average { checkpoints, .. } => {
                refs.extend(checkpoints.iter().map(|c| ("checkpoints", c.as_str(), Wants::Checkpoint)));
            }
            Stage::Select { candidates, .. } => {
                refs.extend(candidates.iter().map(|c| ("candidates", c.as_str(), Wants::Checkpoint)));
            }
            Stage::Eval { policies, .. } => {
                refs.extend(policies.iter().map(|p| ("policies", policy_ref(p).1, Wants::Policy)));
            }
        }
        refs
    }
}

/// What a reference must name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wants {
    /// Datasets.
    Data,
    /// Checkpoints.
    Checkpoint,
    /// Checkpoints or a policy that needs none.
    Policy,
}

/// `LABEL=REF` or `REF` of an eval stage's `policies` (and a select
/// stage's `candidates`): the label its reports are named by, and the
/// reference. Without a label it is the reference with `/` and `.` as `-`
/// (`../model` is `model`, `dagger/seed-1` is `dagger-seed-1`).
pub fn policy_ref(entry: &str) -> (String, &str) {
    match entry.split_once('=') {
        Some((label, r)) => (label.trim().to_string(), r.trim()),
        None => (entry.trim().replace(['/', '.'], "-").trim_matches('-').to_string(), entry.trim()),
    }
}

/// What a reference resolves to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Resolved {
    /// Outputs of an earlier stage: its index, and the outputs named (all of
    /// them, or one).
    Stage {
        /// The stage's index in the recipe.
        index: usize,
        /// Its outputs named, relative to `OUT/NAME` (for a selection: none; its choice).
        outputs: Vec<String>,
    },
    /// A policy that needs no checkpoint.
    Builtin(String),
    /// A folder relative to the recipe file.
    Folder(String),
}

impl Recipe {
    /// Parses and checks a recipe; `origin` (the file) goes into errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, LabError> {
        let recipe: Recipe =
            toml::from_str(text).map_err(|e| LabError::Recipe(format!("{origin} is not a valid recipe: {e}")))?;
        recipe.check().map_err(|e| LabError::Recipe(format!("{origin}: {e}")))?;
        Ok(recipe)
    }

    /// The index of the stage named `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.stages.iter().position(|s| s.name() == name)
    }

    /// Checks names, references and settings; the error says which stage and field.
    pub fn check(&self) -> Result<(), String> {
        if self.stages.is_empty() {
            return Err("no [[stage]]: a recipe needs at least one".into());
        }
        if self.threads == Some(0) {
            return Err("threads = 0: give at least 1, or leave it out for every core".into());
        }
        for (i, stage) in self.stages.iter().enumerate() {
            let name = stage.name();
            let at = |what: String| format!("stage {:?} ({}): {what}", name, stage.kind());
            let ok_name = !name.is_empty()
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
                && !BUILTIN_POLICIES.contains(&name);
            if !ok_name {
                return Err(at(
                    "a name is its folder: use letters, digits, - and _ only, and not oracle, replay or random-corner"
                        .into(),
                ));
            }
            if self.stages[..i].iter().any(|s| s.name() == name) {
                return Err(at("another stage has this name already: give each stage its own".into()));
            }
            self.check_settings(stage).map_err(at)?;
            for (field, r, wants) in stage.references() {
                self.resolve(i, r, wants).map_err(|e| at(format!("{field} {r:?}: {e}")))?;
            }
        }
        Ok(())
    }

    fn check_settings(&self, stage: &Stage) -> Result<(), String> {
        let draw_ok = |sides: &[usize; 2], rotate_deg: &[f64; 2]| {
            if sides[0] < 2 || sides[0] > sides[1] {
                return Err(format!("sides = {sides:?}: give [MIN, MAX] particles with 2 <= MIN <= MAX"));
            }
            let [lo, hi] = *rotate_deg;
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && hi - lo <= 360.0) {
                return Err(format!(
                    "rotate_deg = {rotate_deg:?}: give [MIN, MAX] degrees, MIN <= MAX, at most 360 apart"
                ));
            }
            Ok(())
        };
        let tasks_ok = |tasks: &[Task]| {
            if tasks.is_empty() {
                return Err("tasks = []: give at least one task, or leave it out for the paper's four".to_string());
            }
            if let Some(t) = tasks.iter().enumerate().find_map(|(k, t)| tasks[..k].contains(t).then_some(t)) {
                return Err(format!("tasks: {t} is given twice"));
            }
            Ok(())
        };
        match stage {
            Stage::DatagenRandom { configs, horizon, corner_bias, sides, rotate_deg, .. } => {
                if *configs == 0 || *horizon == 0 {
                    return Err("configs and horizon must be at least 1".into());
                }
                if !(0.0..=1.0).contains(corner_bias) {
                    return Err(format!("corner_bias = {corner_bias}: give a probability from 0 to 1"));
                }
                draw_ok(sides, rotate_deg)
            }
            Stage::DatagenExpert { tasks, episodes, sides, rotate_deg, .. }
            | Stage::DatagenOnPolicy { tasks, episodes, sides, rotate_deg, .. } => {
                if *episodes == 0 {
                    return Err("episodes = 0: give at least 1".into());
                }
                tasks_ok(tasks)?;
                draw_ok(sides, rotate_deg)
            }
            Stage::Train { data, seeds, expect_digest, config, .. } => {
                if data.is_empty() {
                    return Err("data = []: name at least one data stage".into());
                }
                if let Some(s) = seeds.iter().enumerate().find_map(|(k, s)| seeds[..k].contains(s).then_some(s)) {
                    return Err(format!("seeds: {s} is given twice"));
                }
                let runs = seeds.len().max(1);
                if !expect_digest.is_empty() && expect_digest.len() != runs {
                    return Err(format!(
                        "expect_digest has {} digests for {runs} runs: give one a seed, in the order of seeds",
                        expect_digest.len()
                    ));
                }
                config.validate().map_err(|e| format!("config: {e}"))
            }
            Stage::Average { checkpoints, shares, .. } => {
                if !shares.is_empty() && shares.len() != checkpoints.len() {
                    return Err(format!(
                        "{} shares for {} checkpoint references: give one share per reference",
                        shares.len(),
                        checkpoints.len()
                    ));
                }
                if let Some(s) = shares.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
                    return Err(format!("shares: {s} is not a positive number"));
                }
                Ok(())
            }
            Stage::Select { candidates, tasks, views, .. } => {
                if candidates.len() < 2 {
                    return Err("candidates: give at least two, the reference first".into());
                }
                if views.is_empty() {
                    return Err("views = []: give at least one reading".into());
                }
                tasks_ok(tasks)
            }
            Stage::Eval { policies, tasks, views, .. } => {
                if policies.is_empty() || views.is_empty() {
                    return Err("give at least one policy and one reading (views)".into());
                }
                let labels: Vec<String> = policies.iter().map(|p| policy_ref(p).0).collect();
                for (k, l) in labels.iter().enumerate() {
                    if l.is_empty() || !l.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
                    {
                        return Err(format!(
                            "policies: the label {l:?} is not a file name: write LABEL=REF with letters, digits, -, _ and ."
                        ));
                    }
                    if labels[..k].contains(l) {
                        return Err(format!(
                            "policies: two policies are labelled {l:?}: write LABEL=REF to tell them apart"
                        ));
                    }
                }
                tasks_ok(tasks)
            }
        }
    }

    /// Resolves the reference `r` made by stage `at` to what it names.
    pub fn resolve(&self, at: usize, r: &str, wants: Wants) -> Result<Resolved, String> {
        if BUILTIN_POLICIES.contains(&r) {
            return if wants == Wants::Policy {
                Ok(Resolved::Builtin(r.to_string()))
            } else {
                Err(format!("{r} is a policy without a checkpoint: name a stage that makes checkpoints"))
            };
        }
        let (head, output) = match r.split_once('/') {
            Some((h, o)) => (h, Some(o)),
            None => (r, None),
        };
        let Some(index) = self.index(head) else {
            // Not a stage: a folder relative to the recipe file.
            return if wants == Wants::Data {
                Err("no stage of this name: data comes from an earlier data stage".into())
            } else {
                Ok(Resolved::Folder(r.to_string()))
            };
        };
        if index >= at {
            return Err("that stage runs later (or is this one): name an earlier stage".into());
        }
        let stage = &self.stages[index];
        let fits = match wants {
            Wants::Data => stage.makes_data(),
            Wants::Checkpoint | Wants::Policy => stage.makes_checkpoints(),
        };
        if !fits {
            let what = if wants == Wants::Data { "datasets" } else { "checkpoints" };
            return Err(format!("stage {head:?} ({}) makes no {what}", stage.kind()));
        }
        let all = stage.outputs();
        let outputs = match output {
            None => all,
            Some(o) if all.iter().any(|a| a == o) => vec![o.to_string()],
            Some(o) => {
                return Err(format!(
                    "stage {head:?} has no output {o:?}; its outputs: {}",
                    if all.iter().all(String::is_empty) {
                        "only the folder itself".to_string()
                    } else {
                        all.join(", ")
                    }
                ));
            }
        };
        if wants != Wants::Data && outputs.len() > 1 && self.stages[at].kind() != "average" {
            return Err(format!(
                "stage {head:?} makes {} checkpoints ({}): name one, as {head}/{}",
                outputs.len(),
                outputs.join(", "),
                outputs[0]
            ));
        }
        Ok(Resolved::Stage { index, outputs })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = r#"
about = "a test"
[[stage]]
name = "random"
kind = "datagen-random"
configs = 4
seed = 1
sides = [14, 18]

[[stage]]
name = "expert"
kind = "datagen-expert"
tasks = ["double-triangle"]
episodes = 2
seed = 2

[[stage]]
name = "pre"
kind = "train"
data = ["random"]
seeds = [0, 1]
[stage.config]
epochs = 1
[stage.config.model]
preset = "cpu"

[[stage]]
name = "soup"
kind = "average"
checkpoints = ["pre"]

[[stage]]
name = "fine"
kind = "train"
data = ["expert/double-triangle", "random"]
init = "soup"
[stage.config]
epochs = 1

[[stage]]
name = "pick"
kind = "select"
candidates = ["soup", "fine"]

[[stage]]
name = "final"
kind = "eval"
policies = ["chosen=pick", "oracle", "../model"]
"#;

    #[test]
    fn a_recipe_parses_and_its_references_resolve() {
        let r = Recipe::parse(TINY, "tiny.toml").unwrap();
        assert_eq!(r.stages.len(), 7);
        assert_eq!(r.stages[1].outputs(), vec!["double-triangle"]);
        assert_eq!(r.stages[2].outputs(), vec!["seed-0", "seed-1"]);
        assert_eq!(
            r.resolve(3, "pre", Wants::Checkpoint),
            Ok(Resolved::Stage { index: 2, outputs: vec!["seed-0".into(), "seed-1".into()] })
        );
        assert_eq!(r.resolve(6, "oracle", Wants::Policy), Ok(Resolved::Builtin("oracle".into())));
        assert_eq!(r.resolve(6, "../model", Wants::Policy), Ok(Resolved::Folder("../model".into())));
        assert_eq!(policy_ref("chosen=pick"), ("chosen".into(), "pick"));
        assert_eq!(policy_ref("a/b"), ("a-b".into(), "a/b"));
    }

    #[test]
    fn bad_recipes_are_refused_naming_the_stage_and_field() {
        let cases = [
            (
                TINY.replace("init = \"soup\"", "init = \"final\""),
                "stage \"fine\" (train): init \"final\": that stage runs later",
            ),
            (
                TINY.replace("init = \"soup\"", "init = \"random\""),
                "init \"random\": stage \"random\" (datagen-random) makes no checkpoints",
            ),
            (TINY.replace("\"expert/double-triangle\"", "\"expert/shorts-fold\""), "has no output \"shorts-fold\""),
            (TINY.replace("\"expert/double-triangle\"", "\"nowhere\""), "data \"nowhere\": no stage of this name"),
            (
                TINY.replace("candidates = [\"soup\", \"fine\"]", "candidates = [\"pre\", \"fine\"]"),
                "name one, as pre/seed-0",
            ),
            (TINY.replace("name = \"soup\"", "name = \"pre\""), "another stage has this name"),
            (TINY.replace("configs = 4", "configs = 4\nconfig = 3"), "unknown field `config`"),
            (TINY.replace("epochs = 1\n[stage.config.model]", "epochs = 0\n[stage.config.model]"), "config:"),
            (TINY.replace("seeds = [0, 1]", "seeds = [0, 0]"), "seeds: 0 is given twice"),
            (TINY.replace("\"oracle\", \"../model\"", "\"oracle\", \"oracle\""), "two policies are labelled"),
            (TINY.replace("sides = [14, 18]", "sides = [18, 14]"), "sides = [18, 14]"),
        ];
        for (text, want) in cases {
            let err = Recipe::parse(&text, "tiny.toml").unwrap_err().to_string();
            assert!(err.contains("tiny.toml") && err.contains(want), "want {want:?} in: {err}");
        }
    }
}
