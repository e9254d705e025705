//! Episode archives (MCAP): lossless round trip, a readable prefix from a
//! file cut anywhere, the size of a 5-step episode, and Python's own MCAP
//! reader decoding every channel.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use candle_core::{DType, Device};
use candle_nn::VarBuilder;
use foldsformer_lab::policies::Oracle;
use foldsformer_lab::{Demonstration, EpisodeConfig, Setup, run_episode_observed};
use foldsformer_policy::{Foldsformer, FoldsformerConfig, infer};
use foldsformer_record::archive::{ActionRecord, ArchiveObserver, EpisodeArchive, RunInfo, read_archive};
use foldsformer_sim::{ClothSpec, PickPlace, Renderer, Sim, Task, pick_and_place};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-archive-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_info(task: Task) -> RunInfo {
    RunInfo {
        command: "test".into(),
        task: Some(task.name().into()),
        cloth: "square:30".into(),
        seed: 4,
        policy: "oracle".into(),
        checkpoint: None,
        program_version: env!("CARGO_PKG_VERSION").into(),
        extra: Default::default(),
    }
}

/// An oracle episode of all-corners-inward archived as it runs.
fn archived_episode(dir: &Path) -> (PathBuf, foldsformer_lab::Episode) {
    let setup = Setup::default();
    let task = Task::AllCornersInward;
    let demo = Demonstration::record(task, &ClothSpec::square(30), &setup.sim, &setup.pick, setup.camera).unwrap();
    let config = EpisodeConfig { cloth: ClothSpec { rotate_deg: 20.0, ..ClothSpec::square(30) }, seed: 4 };
    let path = dir.join("episode.mcap");
    let mut obs = ArchiveObserver::new(&path, run_info(task), setup.camera);
    let ep = run_episode_observed(task, &config, &mut Oracle::default(), &demo, &setup, &mut obs).unwrap();
    assert!(path.exists() && !path.with_extension("mcap.part").exists(), "the episode's end finishes the archive");
    assert_eq!(obs.finish().unwrap().as_deref(), Some(path.as_path()));
    (path, ep)
}

#[test]
fn the_round_trip_is_lossless() {
    let dir = tmp("roundtrip");
    let (path, ep) = archived_episode(&dir);
    let a = read_archive(&path).unwrap();
    assert_eq!(a.truncated, None);
    assert_eq!(a.run, run_info(Task::AllCornersInward));
    assert_eq!(a.actions.len(), 4);
    assert_eq!(a.observations.len(), 5);
    let start = Sim::new(Setup::default().sim, &ep.config.cloth).unwrap();
    assert_eq!(a.observations[0].positions, start.cloth().positions, "start state bit for bit");
    for (k, step) in ep.steps.iter().enumerate() {
        assert_eq!(a.observations[k].depth_m, step.observation_depth_m, "depth {k} bit for bit");
        assert_eq!(a.observations[k + 1].positions, step.positions_after, "particles {} bit for bit", k + 1);
        assert_eq!(
            a.actions[k],
            ActionRecord {
                step: k,
                pick_px: step.pick_px,
                place_px: step.place_px,
                action: step.action,
                grasped: step.grasped
            }
        );
        assert_eq!(a.metrics[k]["mask_area_px"].as_u64(), Some(step.metrics.mask_area_px as u64));
    }
    assert_eq!(a.observations[4].depth_m, ep.final_frame.depth_m);
    assert_eq!(a.observations[4].mask, ep.final_frame.mask);
    assert_eq!(a.observations[4].rgb, ep.final_frame.rgb);
    assert!(a.observations.windows(2).all(|w| w[1].t_s > w[0].t_s), "simulated time runs forward");
}

#[test]
fn a_cut_archive_gives_its_completed_steps_or_a_clear_error() {
    let dir = tmp("cut");
    let (path, _) = archived_episode(&dir);
    let full = read_archive(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut seen_steps = std::collections::BTreeSet::new();
    for k in 1..40 {
        let cut = bytes.len() * k / 40;
        let p = dir.join(format!("cut-{k}.mcap"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        match read_archive(&p) {
            Ok(a) => {
                assert!(a.truncated.is_some(), "cut at {cut} of {} reads as whole", bytes.len());
                let n = a.actions.len();
                seen_steps.insert(n);
                assert!(n <= 4 && a.observations.len() == n + 1 && a.metrics.len() == n);
                assert_eq!(a.observations[..], full.observations[..=n], "the prefix is the file's own");
                assert_eq!(a.actions[..], full.actions[..n]);
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(&format!("cut-{k}.mcap")), "{msg}");
            }
        }
    }
    assert!(seen_steps.len() >= 3, "cuts across the file give several prefixes: {seen_steps:?}");
    std::fs::write(dir.join("junk.mcap"), b"this is not mcap at all").unwrap();
    let e = read_archive(&dir.join("junk.mcap")).unwrap_err().to_string();
    assert!(e.contains("junk.mcap") && e.contains("not an MCAP file"), "{e}");
}

#[test]
fn a_five_step_episode_at_224_px_takes_less_than_a_megabyte() {
    // Five corner pick-and-places with an (untrained) cpu-preset network's
    // heatmaps and the solver's state at each observation, so the file
    // holds what a learned policy's episode holds (as `ArchiveObserver`
    // writes it).
    let dir = tmp("size");
    let setup = Setup::default();
    let cfg = FoldsformerConfig::cpu();
    let varmap = foldsformer_policy::init::init_varmap(&cfg, 1, &Device::Cpu).unwrap();
    let model = Arc::new(Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap());
    let spec = ClothSpec { rotate_deg: 15.0, ..ClothSpec::square(54) };
    let mut sim = Sim::new(setup.sim.clone(), &spec).unwrap();
    let mut renderer = Renderer::new(setup.camera);
    let mut frame = renderer.render(sim.cloth());
    let path = dir.join("five.mcap");
    let mut a = EpisodeArchive::create(&path, &run_info(Task::AllCornersInward), &setup.camera).unwrap();
    a.solver_state(sim.time_s(), &sim.solver_state_bytes()).unwrap();
    a.observation(0, sim.time_s(), &frame, &sim.cloth().positions).unwrap();
    let goals = vec![frame.depth_m.clone(); 5];
    for step in 0..5 {
        let refs: Vec<&[f32]> = goals.iter().map(Vec::as_slice).collect();
        let inf = infer(&model, &frame.depth_m, &refs, &frame.mask, 224, false).unwrap();
        let up = |m: &[f32]| -> Vec<f32> { (0..224 * 224).map(|i| m[(i / 224 / 2) * 112 + (i % 224) / 2]).collect() };
        let corner = foldsformer_sim::keypoints::grid_keypoints(sim.cloth()).expect("a grid cloth")[step % 4];
        let action = PickPlace::new(corner.xy(), corner.xy() * 0.3);
        let t = sim.time_s();
        let report = pick_and_place(&mut sim, &action, &setup.pick).unwrap();
        renderer.render_into(sim.cloth(), &mut frame);
        let rec = ActionRecord { step, pick_px: inf.pick_px, place_px: inf.place_px, action, grasped: report.grasped };
        a.action(t, &rec, [Some(&up(&inf.pick_heatmap)), Some(&up(&inf.place_heatmap))], &[]).unwrap();
        a.solver_state(sim.time_s(), &sim.solver_state_bytes()).unwrap();
        a.observation(step + 1, sim.time_s(), &frame, &sim.cloth().positions).unwrap();
        a.end_step(step, sim.time_s(), serde_json::json!({ "mask_area_px": frame.mask_area_px() })).unwrap();
    }
    let path = a.finish().unwrap();
    let size = std::fs::metadata(&path).unwrap().len();
    eprintln!("5-step episode: {size} bytes");
    assert!(size < 1_000_000, "{size} bytes");
    assert_eq!(read_archive(&path).unwrap().actions.len(), 5);
}

#[test]
fn python_reads_every_channel_without_our_code() {
    let dir = tmp("python");
    let (path, _) = archived_episode(&dir);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/read_archive.py");
    let have = Command::new("python3").args(["-c", "import mcap, mcap_protobuf"]).status().is_ok_and(|s| s.success());
    if !have {
        // .ci/run installs the packages and sets this, so there the test cannot skip.
        assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_PYTHON").is_none(),
            "python3 with mcap and mcap-protobuf-support is required (pip install mcap mcap-protobuf-support)"
        );
        eprintln!("skipped: python3 -m pip install mcap mcap-protobuf-support to run this check");
        return;
    }
    let o = Command::new("python3").arg(&script).arg(&path).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for (topic, n) in [
        ("/camera/depth", 5),
        ("/camera/mask", 5),
        ("/camera/rgb", 5),
        ("/cloth/particles", 5),
        ("/sim/solver_state", 5),
        ("/actions", 4),
        ("/metrics", 4),
        ("/camera/calibration", 1),
    ] {
        assert_eq!(v["counts"][topic].as_u64(), Some(n), "{topic}: {v}");
    }
    assert_eq!(v["metadata"]["task"], "all-corners-inward");
}

/// Whether Python has viser and mcap; without them the viser checks skip,
/// unless FOLDSFORMER_REQUIRE_VISER is set (.ci/run sets it when `pip
/// install viser` succeeded there).
fn have_viser() -> bool {
    let have =
        Command::new("python3").args(["-c", "import viser, mcap, mcap_protobuf"]).status().is_ok_and(|s| s.success());
    if !have {
        assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_VISER").is_none(),
            "viser is required here (pip install viser mcap mcap-protobuf-support)"
        );
        eprintln!("skipped: pip install viser mcap mcap-protobuf-support to run this check");
    }
    have
}

#[test]
fn the_viser_bridge_replays_an_archive() {
    if !have_viser() {
        return;
    }
    let dir = tmp("viser");
    let (path, _) = archived_episode(&dir);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/viser/replay.py");
    let port = (20_000 + std::process::id() % 20_000).to_string();
    let o = Command::new("python3").arg(&script).arg("--check").arg("--port").arg(&port).arg(&path).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("ok: 5 observations"), "{out}");
}

/// `replay.py --follow` on an archive while it is written: it shows the
/// completed steps of the `.part` file, then the whole episode once the
/// file is finished (renamed), and with `--check` exits saying so.
#[test]
fn the_viser_bridge_follows_an_archive_as_it_is_written() {
    if !have_viser() {
        return;
    }
    let dir = tmp("viser-follow");
    let (path, _) = archived_episode(&dir);
    let bytes = std::fs::read(&path).unwrap();
    let target = dir.join("followed.mcap");
    let part = dir.join("followed.mcap.part");
    // Being written: the first half of the file (its first completed steps).
    std::fs::write(&part, &bytes[..bytes.len() / 2]).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/viser/replay.py");
    let port = (40_000 + std::process::id() % 20_000).to_string();
    let child = Command::new("python3")
        .arg(&script)
        .args(["--follow", "--check", "--timeout", "120", "--port", &port])
        .arg(&target)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(8));
    // Finished: the whole file under its name, the part gone (as the writer does).
    std::fs::write(&target, &bytes).unwrap();
    std::fs::remove_file(&part).unwrap();
    let o = child.wait_with_output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    let seen: Vec<usize> = out
        .split("followed ")
        .nth(1)
        .and_then(|r| r.split(" observations").next())
        .map(|r| r.split(" -> ").filter_map(|n| n.trim().parse().ok()).collect())
        .unwrap_or_default();
    assert!(seen.len() >= 2 && seen[0] >= 1 && seen[0] < 5 && *seen.last().unwrap() == 5, "{out}");
}

#[test]
fn an_authored_demonstration_in_memory_is_the_file_byte_for_byte() {
    // What the browser's Save demonstration downloads is what the desktop writes.
    let setup = Setup::default();
    let cloth = ClothSpec::square(30);
    let flat = Renderer::new(setup.camera).render(Sim::new(setup.sim.clone(), &cloth).unwrap().cloth());
    let act = |pick: [f32; 2], place: [f32; 2]| {
        let a = PickPlace::from_pixels(
            &setup.camera,
            &flat.depth_m,
            nalgebra::Vector2::new(pick[0], pick[1]),
            nalgebra::Vector2::new(place[0], place[1]),
        )
        .unwrap();
        (pick, place, a)
    };
    let authored = foldsformer_record::Authored {
        task: Task::DoubleTriangle,
        cloth,
        actions: vec![act([80.0, 80.0], [143.0, 143.0]), act([143.0, 80.0], [80.0, 143.0])],
    };
    let dir = tmp("authored");
    let (on_disk, file) = foldsformer_record::write_authored(&dir, &authored, &setup).unwrap();
    let (in_memory, bytes) =
        foldsformer_record::authored_bytes(&dir.join("memory/demo.mcap"), &authored, &setup).unwrap();
    assert_eq!(in_memory.frames_m, on_disk.frames_m, "the same frames");
    assert_eq!(in_memory.frames_m.len(), 3);
    assert_eq!(bytes, std::fs::read(&file).unwrap(), "the same file");
    assert!(!dir.join("memory").exists(), "nothing written to disk");
    // The wrong number of actions is refused, before anything is made.
    let short = foldsformer_record::Authored { actions: authored.actions[..1].to_vec(), ..authored.clone() };
    let err = foldsformer_record::authored_bytes(&dir.join("short.mcap"), &short, &setup).unwrap_err().to_string();
    assert!(err.contains("2 steps but 1 actions"), "{err}");
}
