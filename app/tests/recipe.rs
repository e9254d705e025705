//! `foldsformer recipe run` end to end on a tiny recipe of every stage
//! kind: it finishes; killed in its second stage and run again with the
//! same command it finishes with the same weights, choice and reports as
//! an uninterrupted run; a third run skips every stage; a changed stage is
//! refused; the shipped recipes parse and name folders that exist.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn foldsformer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_foldsformer")).env("FOLDSFORMER_RERUN", "off").args(args).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-recipe-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A tiny network at 56 px, as the recipe's inline configuration.
const NET: &str = "[stage.config.model]\npreset = \"cpu\"\nimg_px = 56\npatch_px = 8\ndim = 16\nheads = 2\nblocks = 1\n\
                   mlp_hidden = 32\ndecoder_channels = [8, 8, 8]\n[stage.config.data]\nval_fraction = 0.25\n";

/// Every stage kind, at the smallest sizes; the second stage trains long
/// enough to be killed while it runs.
fn tiny_recipe(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("configs.json"), r#"[{"cloth": {"kind": "square", "n": 30}, "rotate_deg": 10}]"#).unwrap();
    let demos = repo().join("demos");
    let text = format!(
        r#"about = "a tiny recipe of every stage kind"
demos = "{demos}"
threads = 1

[[stage]]
name = "random"
kind = "datagen-random"
configs = 4
horizon = 4
seed = 5
sides = [14, 18]

[[stage]]
name = "pretrain"
kind = "train"
data = ["random"]
[stage.config]
seed = 3
epochs = 40
batch = 4
threads = 1
checkpoint_every = 2
{NET}
[[stage]]
name = "expert"
kind = "datagen-expert"
tasks = ["double-triangle"]
episodes = 2
seed = 2
sides = [14, 18]

[[stage]]
name = "finetune"
kind = "train"
data = ["expert"]
init = "pretrain"
[stage.config]
epochs = 1
batch = 4
threads = 1
{NET}
[[stage]]
name = "own"
kind = "datagen-on-policy"
tasks = ["double-triangle"]
policy = "finetune"
episodes = 1
seed = 5
sides = [14, 18]

[[stage]]
name = "dagger"
kind = "train"
data = ["expert/double-triangle", "own"]
init = "finetune"
seeds = [0, 1]
[stage.config]
epochs = 1
batch = 4
threads = 1
{NET}
[[stage]]
name = "soup"
kind = "average"
checkpoints = ["dagger"]

[[stage]]
name = "choice"
kind = "select"
candidates = ["finetune", "dagger/seed-0", "dagger/seed-1", "soup"]
tasks = ["double-triangle"]
configs = "configs.json"

[[stage]]
name = "final"
kind = "eval"
policies = ["chosen=choice", "oracle"]
tasks = ["double-triangle"]
configs = "configs.json"
pair = true
"#,
        demos = demos.display()
    );
    let file = dir.join("tiny.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// What a finished run made: every training stage's digests, the choice, the final reports' figures.
fn results(out: &Path) -> (Vec<serde_json::Value>, serde_json::Value, Vec<f64>) {
    let digests = ["pretrain", "finetune", "dagger", "soup"]
        .iter()
        .map(|s| json(&out.join(s).join("stage.json"))["digests"].clone())
        .collect();
    let chosen = json(&out.join("choice/stage.json"))["chosen"].clone();
    let finals = ["chosen-one-double-triangle.json", "oracle-one-double-triangle.json"]
        .iter()
        .map(|f| json(&out.join("final").join(f))["mean_mm"].as_f64().unwrap())
        .collect();
    (digests, chosen, finals)
}

#[test]
fn a_tiny_recipe_runs_resumes_after_a_kill_and_skips_what_is_finished() {
    let dir = tmp("tiny");
    let recipe = tiny_recipe(&dir);
    let r = recipe.to_str().unwrap();

    // Uninterrupted.
    let whole = dir.join("whole");
    let o = foldsformer(&["recipe", "run", r, "--out", whole.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("recipe finished"), "{text}");
    for stage in ["random", "pretrain", "expert", "finetune", "own", "dagger", "soup", "choice", "final"] {
        assert!(whole.join(stage).join("stage.json").is_file(), "{stage} finished");
    }
    assert!(
        whole.join("dagger/seed-0/checkpoint.json").is_file() && whole.join("dagger/seed-1/checkpoint.json").is_file()
    );
    let soup = json(&whole.join("soup/checkpoint.json"));
    assert_eq!(soup["averaged_from"].as_array().map(Vec::len), Some(2), "the average of both seeds");
    let summary = std::fs::read_to_string(whole.join("final/summary.jsonl")).unwrap();
    assert_eq!(summary.lines().count(), 2, "{summary}");
    let oracle: serde_json::Value = serde_json::from_str(summary.lines().nth(1).unwrap()).unwrap();
    assert_eq!((oracle["label"].as_str(), oracle["mean_mm"].as_f64()), (Some("oracle"), Some(0.0)), "{oracle}");
    assert!(oracle.get("load_average_at_start").is_some(), "the load is recorded");
    // The summary copies the report's figures digit for digit.
    let report = std::fs::read_to_string(whole.join("final/chosen-one-double-triangle.json")).unwrap();
    let literal = report.lines().find_map(|l| l.strip_prefix("  \"mean_mm\": ")).unwrap().trim_end_matches(',');
    assert!(summary.lines().next().unwrap().contains(&format!("\"mean_mm\":{literal},")), "{summary}\n{report}");
    assert!(text.contains("Lowest mean fraction"), "the selection's table is printed: {text}");
    let (digests, chosen, finals) = results(&whole);
    assert!(chosen.is_string(), "{chosen}");
    assert!(finals[0].is_finite() && finals[0] > 0.0, "{finals:?}");

    // Killed while its second stage trains, then the same command again.
    let broken = dir.join("broken");
    let mut child = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .env("FOLDSFORMER_RERUN", "off")
        .args(["recipe", "run", r, "--out", broken.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !broken.join("pretrain/checkpoint.json").is_file() {
        assert!(start.elapsed() < Duration::from_secs(300), "the second stage did not start");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(broken.join("random/stage.json").is_file(), "the first stage had finished");
    assert!(!broken.join("pretrain/stage.json").exists(), "killed inside the second stage");
    let ckpt = json(&broken.join("pretrain/checkpoint.json"));
    assert_eq!(ckpt["complete"].as_bool(), Some(false), "killed mid-training");
    let o = foldsformer(&["recipe", "run", r, "--out", broken.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("\"random\" (datagen-random): finished earlier, skipped"), "{text}");
    assert!(json(&broken.join("pretrain/stage.json"))["commands"][0].as_str().unwrap().contains("--resume"), "resumed");
    assert_eq!(results(&broken), (digests, chosen, finals), "the same result as the uninterrupted run");

    // Run again: nothing to do.
    let o = foldsformer(&["recipe", "run", r, "--out", whole.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.matches("finished earlier, skipped").count() == 9, "{text}");

    // A changed stage is refused, naming it, and nothing is overwritten.
    let changed = dir.join("changed.toml");
    std::fs::write(&changed, std::fs::read_to_string(&recipe).unwrap().replace("episodes = 2", "episodes = 3"))
        .unwrap();
    let before = std::fs::read(whole.join("final/summary.jsonl")).unwrap();
    let o = foldsformer(&["recipe", "run", changed.to_str().unwrap(), "--out", whole.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("stage \"expert\"") && err.contains("another definition"), "{err}");
    assert_eq!(std::fs::read(whole.join("final/summary.jsonl")).unwrap(), before);
    assert_eq!(std::fs::read_to_string(whole.join("recipe.toml")).unwrap(), std::fs::read_to_string(&recipe).unwrap());

    // `plan` prints the commands of what is left.
    let o = foldsformer(&["recipe", "plan", changed.to_str().unwrap(), "--out", dir.join("fresh").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("foldsformer datagen random --configs 4"), "{text}");
    assert!(!dir.join("fresh").exists(), "plan writes nothing");
}

#[test]
fn bad_recipes_get_one_clear_error() {
    let dir = tmp("bad");
    let recipe = tiny_recipe(&dir);
    let text = std::fs::read_to_string(&recipe).unwrap();
    for (edit, want) in [
        (
            text.replace("init = \"pretrain\"", "init = \"final\""),
            "stage \"finetune\" (train): init \"final\": that stage runs later",
        ),
        (text.replace("policy = \"finetune\"", "policy = \"no/such/run\""), "holds no checkpoint"),
        (text.replace("configs = \"configs.json\"\npair", "configs = \"none.json\"\npair"), "configs \"none.json\""),
        (text.replace("kind = \"average\"", "kind = \"soup\""), "unknown variant `soup`"),
    ] {
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, edit).unwrap();
        let o = foldsformer(&["recipe", "run", bad.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("bad.toml") && err.contains(want), "want {want:?}: {err}");
        assert!(!dir.join("out").exists(), "nothing written");
    }
    let o = foldsformer(&[
        "recipe",
        "run",
        dir.join("missing.toml").to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("cannot read the recipe"));
}

/// Every recipe under `demos/` (a TOML file with stages), found by walking
/// the folder, so that a new recipe is checked without being listed here.
fn shipped_recipes() -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut dirs = vec![repo().join("demos")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "toml")
                && std::fs::read_to_string(&path).unwrap().contains("[[stage]]")
            {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

#[test]
fn the_shipped_recipes_parse_and_plan() {
    let recipes = shipped_recipes();
    for file in ["demos/model/recipe.toml", "demos/table1.toml", "demos/any-pose/ablations.toml"] {
        assert!(recipes.contains(&repo().join(file)), "{file} not found among {recipes:?}");
    }
    for path in &recipes {
        let file = path.display();
        let out = tmp("plan").join("run");
        let o = foldsformer(&["recipe", "plan", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{file}: {text}\n{}", String::from_utf8_lossy(&o.stderr));
        assert!(text.contains("to run") && !text.contains("finished"), "{file}: {text}");
    }
}
