//! General demonstrations on disk: an episode archive (`archive`), the
//! demonstrator's run on the demonstration cloth, usually `demo.mcap` in a
//! folder such as `demos/double-triangle/`. Its depth frames are the
//! sub-goal frames, bit for bit; its actions are the demonstration's.
//! Metadata `foldsformer.run` says `command = demo`, the task, the cloth
//! (JSON) and `subgoal_frames`.

use std::path::{Path, PathBuf};

use foldsformer_lab::{Act, DemoAction, Demonstration, EpisodeObserver, NoObserver, Observers, Scene, Setup};
use foldsformer_sim::{ClothSpec, PickPlace, Task};

use crate::archive::{ArchiveObserver, ArchivedEpisode, RunInfo, read_archive, read_archive_bytes};
use crate::error::RecordError;

/// The archive's file name in a demonstration folder.
pub const DEMO_FILE: &str = "demo.mcap";

/// A folder's demonstration archive, or the file itself.
pub fn demo_path(path: &Path) -> PathBuf {
    if path.extension().is_some_and(|e| e == "mcap") { path.to_path_buf() } else { path.join(DEMO_FILE) }
}

/// Records the task's demonstrator on `cloth` and archives it to `path`
/// (a folder, which gets `demo.mcap`, or an `.mcap` file).
pub fn make_demo(
    path: &Path,
    task: Task,
    cloth: &ClothSpec,
    setup: &Setup,
) -> Result<(Demonstration, PathBuf), RecordError> {
    make_demo_observed(path, task, cloth, setup, &mut NoObserver)
}

/// `make_demo`, with `also` watching the demonstration being made (a
/// Rerun stream).
pub fn make_demo_observed(
    path: &Path,
    task: Task,
    cloth: &ClothSpec,
    setup: &Setup,
    also: &mut dyn EpisodeObserver,
) -> Result<(Demonstration, PathBuf), RecordError> {
    let file = demo_path(path);
    let run = RunInfo {
        command: "demo".into(),
        task: Some(task.name().into()),
        cloth: serde_json::to_string(cloth).map_err(|e| RecordError::invalid(&file, e.to_string()))?,
        seed: 0,
        policy: "demonstrator".into(),
        checkpoint: None,
        program_version: env!("CARGO_PKG_VERSION").into(),
        extra: [("subgoal_frames".to_string(), format!("{:?}", task.subgoal_frames()))].into(),
    };
    let mut archive = ArchiveObserver::new(&file, run, setup.camera);
    let mut observers = Observers(vec![Box::new(&mut archive), Box::new(also)]);
    let demo = Demonstration::record_observed(task, cloth, &setup.sim, &setup.pick, setup.camera, &mut observers)
        .map_err(|e| RecordError::invalid(&file, e.to_string()))?;
    drop(observers);
    archive.finish()?;
    Ok((demo, file))
}

/// A demonstration authored by hand (in the workbench): the task it shows,
/// the cloth it starts from, and each pick-and-place as clicked (pixels of
/// the view before it) and as executed on the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Authored {
    /// The task the demonstration shows; it needs `task.steps()` actions.
    pub task: Task,
    /// The cloth, laid flat.
    pub cloth: ClothSpec,
    /// (pick px, place px, the action on the table), in order.
    pub actions: Vec<([f32; 2], [f32; 2], PickPlace)>,
}

/// Archives an authored demonstration to `path` (a folder, which gets
/// `demo.mcap`, or an `.mcap` file) by running its actions again from the
/// flat cloth (the simulator is deterministic, so the frames are the ones
/// the author saw), and reads it back.
pub fn write_authored(
    path: &Path,
    authored: &Authored,
    setup: &Setup,
) -> Result<(Demonstration, PathBuf), RecordError> {
    let file = demo_path(path);
    let mut archive = ArchiveObserver::new(&file, authored_run(&file, authored)?, setup.camera);
    record_authored(&file, authored, setup, &mut archive)?;
    archive.finish()?;
    Ok((read_demo(&file)?, file))
}

/// `write_authored` in memory (the browser, which has no files): the
/// demonstration read back from the archive, and the bytes of its
/// `demo.mcap`; `name` names it in errors.
pub fn authored_bytes(
    name: &Path,
    authored: &Authored,
    setup: &Setup,
) -> Result<(Demonstration, Vec<u8>), RecordError> {
    let mut archive = ArchiveObserver::in_memory(name, authored_run(name, authored)?, setup.camera);
    record_authored(name, authored, setup, &mut archive)?;
    let bytes = archive.finish_bytes()?;
    let demo = demo_from_archive(read_archive_bytes(&bytes, name)?, name)?;
    Ok((demo, bytes))
}

/// The run metadata of an authored demonstration.
fn authored_run(file: &Path, authored: &Authored) -> Result<RunInfo, RecordError> {
    let task = authored.task;
    Ok(RunInfo {
        command: "demo".into(),
        task: Some(task.name().into()),
        cloth: serde_json::to_string(&authored.cloth).map_err(|e| RecordError::invalid(file, e.to_string()))?,
        seed: 0,
        policy: "authored".into(),
        checkpoint: None,
        program_version: env!("CARGO_PKG_VERSION").into(),
        extra: [("subgoal_frames".to_string(), format!("{:?}", task.subgoal_frames()))].into(),
    })
}

/// Runs the authored actions again from the flat cloth into `archive`.
fn record_authored(
    file: &Path,
    authored: &Authored,
    setup: &Setup,
    archive: &mut ArchiveObserver,
) -> Result<(), RecordError> {
    let task = authored.task;
    if authored.actions.len() != task.steps() {
        return Err(RecordError::invalid(
            &file,
            format!(
                "{task} has {} steps but {} actions were made: add or undo actions",
                task.steps(),
                authored.actions.len()
            ),
        ));
    }
    let bad = |e: String| RecordError::invalid(file, e);
    let mut scene = Scene::new(&setup.sim, &authored.cloth, setup.camera).map_err(|e| bad(e.to_string()))?;
    scene.start_observed(archive).map_err(|e| bad(e.to_string()))?;
    for (step, (pick_px, place_px, action)) in authored.actions.iter().enumerate() {
        let act = Act { action: *action, pick_px: *pick_px, place_px: *place_px, diagnostics: Default::default() };
        scene.step_observed(step, act, &setup.pick, archive).map_err(|e| bad(e.to_string()))?;
    }
    Ok(())
}

/// Reads a demonstration: a folder holding `demo.mcap`, or the file.
pub fn read_demo(path: &Path) -> Result<Demonstration, RecordError> {
    let file = demo_path(path);
    if !crate::files::exists(&file) {
        let why = if crate::files::exists(&path.join("demo.json")) {
            "this folder holds a demonstration in the old PNG + demo.json format: make it again with `foldsformer demo make`"
        } else if crate::files::is_dir(path) || path.extension().is_some_and(|e| e == "mcap") {
            "missing: no demonstration archive here (`foldsformer demo make --task T --out FOLDER` writes one)"
        } else {
            "no such demonstration folder: make one with `foldsformer demo make`"
        };
        return Err(RecordError::invalid(&file, why));
    }
    demo_from_archive(read_archive(&file)?, &file)
}

/// The demonstration an archive holds; `file` names it in errors.
fn demo_from_archive(a: ArchivedEpisode, file: &Path) -> Result<Demonstration, RecordError> {
    if let Some(why) = &a.truncated {
        return Err(RecordError::invalid(&file, format!("an incomplete demonstration ({why}): make it again")));
    }
    let bad = |why: String| RecordError::invalid(&file, why);
    let task: Task = a
        .run
        .task
        .as_deref()
        .ok_or_else(|| bad("the archive names no task: not a demonstration".into()))?
        .parse()
        .map_err(|e| bad(format!("its task: {e}")))?;
    if a.run.command != "demo" {
        return Err(bad(format!("an archive of `{}`, not a demonstration (`demo make` writes those)", a.run.command)));
    }
    let cloth: ClothSpec =
        serde_json::from_str(&a.run.cloth).map_err(|e| bad(format!("its cloth is not a cloth description: {e}")))?;
    let demo = Demonstration {
        task,
        cloth,
        width_px: a.width_px,
        frames_m: a.observations.into_iter().map(|o| o.depth_m).collect(),
        actions: a
            .actions
            .iter()
            .map(|r| DemoAction {
                pick_px: r.pick_px,
                place_px: r.place_px,
                pick_m: r.action.pick_m,
                place_m: r.action.place_m,
            })
            .collect(),
    };
    demo.validate().map_err(|e| bad(e.to_string()))?;
    Ok(demo)
}
