//! Rerun: an episode streams every documented entity on the `step` and
//! `sim_time` timelines with the fold's motion in between; a command's
//! `.rrd` file holds one recording per episode and `rerun rrd verify`
//! accepts it; `rerun mcap convert` turns our MCAP archive into Rerun
//! images and points. The CLI checks need `rerun` (pip install
//! rerun-sdk==0.36.3); they skip without it unless FOLDSFORMER_REQUIRE_RERUN
//! is set (as .ci/run does).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use candle_core::{DType, Device};
use candle_nn::VarBuilder;
use foldsformer_lab::policies::{Learned, Oracle};
use foldsformer_lab::{Demonstration, EpisodeConfig, EpisodeObserver, Setup, expert_states, run_episode_observed};
use foldsformer_policy::{Foldsformer, FoldsformerConfig};
use foldsformer_record::archive::{ArchiveObserver, RunInfo};
use foldsformer_sim::{ClothSpec, Task};
use foldsformer_stream::{APP_ID, RerunObserver, StreamConfig, Streamer, Target};
use rerun::log::{Chunk, LogMsg};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-rerun-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Per entity: the archetypes logged to it, the timelines its rows carry,
/// and its rows with and without a `step` time.
#[derive(Debug, Default)]
struct Seen {
    archetypes: BTreeSet<String>,
    timelines: BTreeSet<String>,
    rows_with_step: usize,
    rows_without_step: usize,
}

fn summarise(messages: &[LogMsg]) -> BTreeMap<String, Seen> {
    let mut out: BTreeMap<String, Seen> = BTreeMap::new();
    for m in messages {
        let LogMsg::ArrowMsg(store, arrow) = m else { continue };
        if store.is_blueprint() {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        let seen = out.entry(chunk.entity_path().to_string().trim_start_matches('/').to_string()).or_default();
        for d in chunk.component_descriptors() {
            if let Some(a) = d.archetype {
                seen.archetypes.insert(a.short_name().to_string());
            }
        }
        let names: BTreeSet<String> = chunk.timelines().keys().map(|t| t.to_string()).collect();
        if names.contains("step") {
            seen.rows_with_step += chunk.num_rows();
        } else if !chunk.is_static() {
            seen.rows_without_step += chunk.num_rows();
        }
        seen.timelines.extend(names);
    }
    out
}

fn untrained_policy() -> Learned {
    let cfg = FoldsformerConfig::cpu();
    let varmap = foldsformer_policy::init::init_varmap(&cfg, 3, &Device::Cpu).unwrap();
    let model = Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
    let mut p = Learned::new(Arc::new(model), "untrained cpu preset");
    p.capture_attention = true;
    p
}

#[test]
fn an_episode_streams_every_entity_with_its_motion() {
    let setup = Setup::default();
    let task = Task::AllCornersInward;
    let demo = Demonstration::record(task, &ClothSpec::square(20), &setup.sim, &setup.pick, setup.camera).unwrap();
    let config = EpisodeConfig { cloth: ClothSpec { rotate_deg: 10.0, ..ClothSpec::square(20) }, seed: 1 };
    let (rec, storage) = rerun::RecordingStreamBuilder::new(APP_ID).memory().unwrap();
    let mut obs = RerunObserver::new(rec, setup.camera, StreamConfig::default(), "test episode");
    let (expert, _) = expert_states(task, &config.cloth, &setup).unwrap();
    obs.expert(&expert);
    let ep = run_episode_observed(task, &config, &mut untrained_policy(), &demo, &setup, &mut obs).unwrap();
    drop(obs);
    let seen = summarise(&storage.take());
    let expect = [
        ("world/cloth/particles", "Points3D"),
        ("world/cloth/mesh", "Mesh3D"),
        ("world/actions", "Arrows3D"),
        ("world/picker", "Points3D"),
        ("camera", "Pinhole"),
        ("world/camera", "LineStrips3D"),
        ("world/table", "Mesh3D"),
        ("camera/depth", "DepthImage"),
        ("camera/actions", "Arrows2D"),
        ("policy/pick_heatmap", "Image"),
        ("policy/pick_heatmap/observation", "DepthImage"),
        ("policy/place_heatmap", "Image"),
        ("policy/attention", "Image"),
        ("metrics/mask_area_px", "Scalars"),
        ("metrics/mean_distance_to_expert_mm", "Scalars"),
        ("log", "TextLog"),
    ];
    for (path, archetype) in expect {
        let s = seen.get(path).unwrap_or_else(|| panic!("{path} was not logged; logged: {:?}", seen.keys()));
        assert!(s.archetypes.contains(archetype), "{path}: {:?}, not {archetype}", s.archetypes);
    }
    assert!(
        seen.keys().any(|k| k.starts_with("policy/attention/block")),
        "every attention map has its own entity: {:?}",
        seen.keys()
    );
    // The states between actions on `step` (observations 0..=4) and on
    // `sim_time`; the motion on `sim_time` only, at 25 frames a second.
    let particles = &seen["world/cloth/particles"];
    assert_eq!(particles.rows_with_step, ep.steps.len() + 1);
    assert!(particles.timelines.contains("sim_time") && particles.timelines.contains("step"));
    let frames: u32 = ep.steps.iter().map(|s| s.frames).sum();
    let seconds = f64::from(frames) * f64::from(setup.sim.frame_dt_s);
    let expected = seconds * 25.0;
    let motion = particles.rows_without_step as f64;
    assert!(
        motion > 0.7 * expected && motion < 1.05 * expected + ep.steps.len() as f64,
        "{motion} motion frames for {seconds:.2} s simulated at 25 per second"
    );
    assert_eq!(seen["camera/depth"].rows_with_step, ep.steps.len() + 1);
}

#[test]
fn particles_are_coloured_by_their_distance_to_the_expert() {
    // The oracle folds as the expert does: its final cloth is green where
    // a random policy's is not.
    let setup = Setup::default();
    let task = Task::AllCornersInward;
    let cloth = ClothSpec::square(20);
    let demo = Demonstration::record(task, &cloth, &setup.sim, &setup.pick, setup.camera).unwrap();
    let config = EpisodeConfig { cloth: cloth.clone(), seed: 0 };
    let (expert, _) = expert_states(task, &cloth, &setup).unwrap();
    let ep =
        run_episode_observed(task, &config, &mut Oracle::default(), &demo, &setup, &mut foldsformer_lab::NoObserver)
            .unwrap();
    let c = StreamConfig::default();
    let green = foldsformer_stream::colour::error(0.0, c.error_full_m);
    let last = expert.last().unwrap();
    let colours = foldsformer_stream::episode::particle_colours(ep.final_positions(), Some(last), &c);
    let near = colours.iter().filter(|&&k| k[1] >= green[1] - 10 && k[0] <= green[0] + 40).count();
    assert!(near * 10 >= colours.len() * 9, "{near} of {} particles green", colours.len());
    let start = &ep.steps[0].positions_after;
    let far = foldsformer_stream::episode::particle_colours(start, Some(last), &c);
    assert!(
        far.iter().filter(|k| k[0] > 150).count() > colours.len() / 4,
        "after one step the cloth is far from the final fold"
    );
}

fn rerun_cli() -> bool {
    let ok = Command::new("rerun").arg("--version").output().is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_RERUN").is_none(),
            "FOLDSFORMER_REQUIRE_RERUN is set but `rerun` is not on PATH (pip install rerun-sdk==0.36.3)"
        );
        eprintln!("skipping: no `rerun` CLI (pip install rerun-sdk==0.36.3)");
    }
    ok
}

fn rerun(args: &[&str]) -> String {
    let o = Command::new("rerun").args(args).env("RERUN_ANALYTICS", "0").output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success() && !text.contains("Verification failed"), "rerun {args:?} failed:\n{text}");
    text
}

/// Two oracle episodes of one command, saved as one `.rrd`, and archived.
fn saved_run(dir: &Path) -> (PathBuf, PathBuf) {
    let setup = Setup::default();
    let task = Task::AllCornersInward;
    let demo = Demonstration::record(task, &ClothSpec::square(16), &setup.sim, &setup.pick, setup.camera).unwrap();
    let path = dir.join("run.rrd");
    let streamer = Streamer::open(&Target::Save(Some(path.clone())), "test-run", dir).unwrap();
    let archive = dir.join("episode.mcap");
    for k in 0..2 {
        let config =
            EpisodeConfig { cloth: ClothSpec { rotate_deg: 30.0 * k as f32, ..ClothSpec::square(16) }, seed: k };
        let rec = streamer.recording(&format!("{k:03}"), &format!("episode {k}")).unwrap().unwrap();
        let mut observers = foldsformer_lab::Observers::default();
        observers.0.push(Box::new(RerunObserver::new(rec, setup.camera, StreamConfig::default(), "saved")));
        if k == 0 {
            let run = RunInfo {
                command: "test".into(),
                cloth: serde_json::to_string(&config.cloth).unwrap(),
                ..Default::default()
            };
            observers.0.push(Box::new(ArchiveObserver::new(&archive, run, setup.camera)));
        }
        run_episode_observed(task, &config, &mut Oracle::default(), &demo, &setup, &mut observers).unwrap();
    }
    assert_eq!(streamer.recordings(), 2);
    streamer.flush().unwrap();
    drop(streamer);
    (path, archive)
}

#[test]
fn a_saved_recording_verifies_and_holds_one_recording_per_episode() {
    let dir = tmp("saved");
    let (rrd, _) = saved_run(&dir);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    if !rerun_cli() {
        return;
    }
    rerun(&["rrd", "verify", rrd.to_str().unwrap()]);
    let printed = rerun(&["rrd", "print", rrd.to_str().unwrap()]);
    for id in ["test-run/000", "test-run/001"] {
        assert!(printed.contains(id), "recording {id} missing from:\n{}", &printed[..printed.len().min(2000)]);
    }
    for (entity, column) in [("/camera/depth", "DepthImage:buffer"), ("/world/cloth/particles", "Points3D:positions")] {
        assert!(
            printed.lines().any(|l| l.contains(&format!("- {entity} -")) && l.contains(column)),
            "{entity} has no {column}"
        );
    }
}

#[test]
fn rerun_converts_our_archive_into_images_and_points() {
    let dir = tmp("convert");
    let (_, archive) = saved_run(&dir);
    if !rerun_cli() {
        return;
    }
    let out = dir.join("converted.rrd");
    rerun(&["mcap", "convert", archive.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    rerun(&["rrd", "verify", out.to_str().unwrap()]);
    let printed = rerun(&["rrd", "print", out.to_str().unwrap()]);
    for (entity, column) in [("/camera/depth", "Image:buffer"), ("/cloth/particles", "Points3D:positions")] {
        assert!(
            printed.lines().any(|l| l.contains(&format!("- {entity} -")) && l.contains(column)),
            "converted {entity} has no {column}:\n{}",
            &printed[..printed.len().min(3000)]
        );
    }
}
