//! An evaluation run on disk, made as `foldsformer eval --archive DIR
//! --attention --out DIR/report.json` makes one: the workbench's tests and
//! the browser test (app/web/tests/browser.rs) open it.

use std::path::Path;
use std::sync::Arc;

use foldsformer_lab::policies::Learned;
use foldsformer_lab::{EpisodeObserver, EvalCase, Policy, Setup, evaluate_observed};
use foldsformer_record::archive::{ArchiveObserver, RunInfo};
use foldsformer_sim::Task;

/// `eval --archive dir --attention --out dir/report.json` of the Double
/// Triangle with `model` (a checkpoint folder under `root`) on `cases`.
pub fn evaluate_into(root: &Path, dir: &Path, model: &str, cases: &[EvalCase]) {
    let task = Task::DoubleTriangle;
    let setup = Setup::default();
    let (net, files) = foldsformer_record::checkpoint::load_model(&root.join(model)).unwrap();
    let net = Arc::new(net);
    // The name `eval` gives a network: its checkpoint and its weights' digest.
    let name = format!("foldsformer:{model}@{}", files.state.weights_digest);
    let demo = foldsformer_record::read_demo(&root.join("demos").join(task.name())).unwrap();
    let make = || {
        let mut p = Learned::new(net.clone(), name.clone());
        p.capture_attention = true;
        Box::new(p) as Box<dyn Policy>
    };
    let observe = |k: usize| -> Box<dyn EpisodeObserver> {
        let run = RunInfo {
            command: "eval".into(),
            task: Some(task.name().into()),
            cloth: serde_json::to_string(&cases[k].spec()).unwrap(),
            seed: cases[k].seed,
            policy: name.clone(),
            ..RunInfo::default()
        };
        Box::new(ArchiveObserver::new(&dir.join(format!("{}-{k:03}.mcap", task.name())), run, setup.camera))
    };
    let report = evaluate_observed(task, &make, &demo, cases, &setup, 2, &|_| {}, &observe).unwrap();
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&report).unwrap()).unwrap();
}
