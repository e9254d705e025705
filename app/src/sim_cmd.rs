//! `foldsformer sim ...`: run pick-and-places and write images; benchmarks.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use foldsformer_sim::{
    Camera, ClothShape, ClothSpec, PickPlace, PickPlaceConfig, PixelAction, Renderer, Sim, SimConfig, keypoints,
    pick_and_place,
};
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Lays a cloth flat, runs pixel pick-and-places on it, and writes
    /// depth.png (16-bit, 0.1 mm units), rgb.png, mask.png and summary.json.
    Fold {
        /// The cloth: square:N, rect:NXxNY (particles per side), tshirt or shorts.
        #[arg(long, default_value = "square:55")]
        cloth: ClothShape,
        /// Rotation of the cloth about the vertical axis (deg).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        rotate_deg: f32,
        /// A pick-and-place in pixels of the view (--resolution square), PICK_U,PICK_V:PLACE_U,PLACE_V; repeat for more.
        #[arg(long = "action")]
        actions: Vec<PixelAction>,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Image width and height (px).
        #[arg(long, default_value_t = 224)]
        resolution: u32,
        #[command(flatten)]
        rerun: crate::recording::RerunArgs,
    },
    /// A synthetic real capture: the cloth (after the task's expert's first --steps folds) seen by a
    /// RealSense-like depth camera, tilted, with noise and holes. Writes depth.png (16-bit, mm),
    /// depth.npy (float32, m), mask.png, colour.png (aligned to the depth), calibration.json (the simulator's table as the robot's base)
    /// and truth.json (the camera's pose, the expert's next pick and place). docs/ROBOT.md.
    Capture {
        #[command(flatten)]
        shot: crate::capture_sim::ShotArgs,
        /// The camera's intrinsics, FX,FY,CX,CY (px), for --size [default: a RealSense D435's at 640 x 480].
        #[arg(long)]
        intrinsics: Option<String>,
        /// Image size, WIDTHxHEIGHT (px).
        #[arg(long, default_value = "640x480")]
        size: String,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Times the simulator and the renderer; one line per figure.
    Bench {
        /// Print each figure as a JSON object.
        #[arg(long)]
        json: bool,
        /// Runs per figure (at least 5).
        #[arg(long, default_value_t = 7)]
        runs: usize,
    },
}

pub fn run(command: SimCommand) -> Result<()> {
    match command {
        SimCommand::Fold { cloth, rotate_deg, actions, out, resolution, rerun } => {
            fold(cloth, rotate_deg, &actions, &out, resolution, &rerun)
        }
        SimCommand::Bench { json, runs } => bench(json, runs),
        SimCommand::Capture { shot, intrinsics, size, out } => {
            let (w, h) = size
                .split_once('x')
                .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
                .ok_or_else(|| anyhow::anyhow!("--size {size}: give WIDTHxHEIGHT in pixels, for example 640x480"))?;
            let k = match intrinsics {
                Some(text) => crate::act_cmd::parse_intrinsics(&text, w, h)?,
                None if (w, h) == (640, 480) => foldsformer_sim::Intrinsics::realsense_640x480(),
                None => bail!("--size {size}: give the camera's --intrinsics FX,FY,CX,CY for this size"),
            };
            crate::capture_sim::write(&crate::capture_sim::Shot { args: shot, intrinsics: k }, &out)
        }
    }
}

#[derive(Serialize)]
struct ActionSummary {
    pick_px: [f32; 2],
    place_px: [f32; 2],
    pick_m: [f32; 2],
    place_m: [f32; 2],
    grasped: Option<usize>,
    frames: u32,
    settled: bool,
    wall_ms: f64,
}

#[derive(Serialize)]
struct FoldSummary<'a> {
    program_version: &'static str,
    cloth: &'a ClothSpec,
    particles: usize,
    camera: Camera,
    sim_config: &'a SimConfig,
    pick_place_config: PickPlaceConfig,
    depth_png_units_per_m: f32,
    actions: Vec<ActionSummary>,
    mask_area_px: usize,
}

fn fold(
    shape: ClothShape,
    rotate_deg: f32,
    actions: &[PixelAction],
    out: &Path,
    resolution: u32,
    rerun: &crate::recording::RerunArgs,
) -> Result<()> {
    let config = SimConfig::default();
    let spec = ClothSpec::new(shape).rotated(rotate_deg);
    let camera = Camera::new(resolution)?;
    let mut scene = foldsformer_lab::Scene::new(&config, &spec, camera)?;
    let pick_cfg = PickPlaceConfig::default();
    let run_id = crate::recording::run_id("sim-fold", &shape.to_string().replace(':', "-"));
    let streamer = rerun.open(&run_id)?;
    let mut log = match streamer.recording("", &format!("sim fold of {shape} rotated {rotate_deg} deg"))? {
        Some(rec) => {
            let cloth = scene.sim().cloth();
            let log = foldsformer_stream::EpisodeLog::new(
                rec,
                camera,
                cloth.triangles().to_vec(),
                spec.spacing_m,
                rerun.config(false),
            );
            log.begin(&format!("{run_id}: {} pick-and-places on {shape}", actions.len()))?;
            Some(log)
        }
        None => None,
    };
    if let Some(l) = log.as_mut() {
        l.observation(0, scene.sim().time_s(), &scene.frame().depth_m, &scene.sim().cloth().positions)?;
    }
    let mut done = Vec::new();
    for (k, a) in actions.iter().enumerate() {
        let act = scene.act_at_pixels(a.pick_px, a.place_px).with_context(|| {
            format!("action {} ({},{}:{},{})", k + 1, a.pick_px[0], a.pick_px[1], a.place_px[0], a.place_px[1])
        })?;
        let t = Instant::now();
        let t_s = scene.sim().time_s();
        let mut streamed = Ok(());
        let record = scene.step(act, &pick_cfg, |sim, picker| {
            if let (Some(l), Ok(())) = (log.as_mut(), &streamed) {
                streamed = l.motion(k, sim.time_s(), &sim.cloth().positions, picker.picker_m, picker.holding);
            }
        })?;
        streamed?;
        let wall_ms = t.elapsed().as_secs_f64() * 1000.0;
        match record.grasped {
            Some(p) => say!("action {}: grasped particle {p}, {} frames, {wall_ms:.1} ms", k + 1, record.frames),
            None => say!("action {}: nothing within reach of the pick point; nothing moved", k + 1),
        }
        done.push(ActionSummary {
            pick_px: a.pick_px,
            place_px: a.place_px,
            pick_m: record.action.pick_m,
            place_m: record.action.place_m,
            grasped: record.grasped,
            frames: record.frames,
            settled: record.metrics.settled,
            wall_ms,
        });
        if let Some(l) = log.as_mut() {
            let view = foldsformer_stream::ActionView {
                pick_px: a.pick_px,
                place_px: a.place_px,
                pick_m: record.action.pick_m,
                place_m: record.action.place_m,
                grasped: record.grasped,
                observation_depth_m: &record.observation_depth_m,
                heatmaps: [None, None],
                attention: &[],
            };
            l.action(k, t_s, &view)?;
            l.observation(k + 1, scene.sim().time_s(), &scene.frame().depth_m, &scene.sim().cloth().positions)?;
        }
    }
    drop(log);
    fs::create_dir_all(out).with_context(|| format!("cannot create the output folder {}", out.display()))?;
    let (frame, particles) = (scene.frame(), scene.sim().cloth().len());
    foldsformer_record::images::write_frame_pngs(out, frame)?;
    let summary = FoldSummary {
        program_version: env!("CARGO_PKG_VERSION"),
        cloth: &spec,
        particles,
        camera,
        sim_config: &config,
        pick_place_config: pick_cfg,
        depth_png_units_per_m: foldsformer_record::images::DEPTH_PNG_UNITS_PER_M,
        actions: done,
        mask_area_px: frame.mask_area_px(),
    };
    let path = out.join("summary.json");
    fs::write(&path, serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("cannot write {}", path.display()))?;
    say!("wrote {}/{{depth.png,rgb.png,mask.png,summary.json}}", out.display());
    crate::recording::close_stream(streamer, false)
}

#[derive(Serialize)]
struct BenchLine {
    bench: &'static str,
    median_ms: f64,
    min_ms: f64,
    max_ms: f64,
    runs: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    frames: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    substeps: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ms_per_frame: Option<f64>,
    threads: usize,
}

/// Median, minimum and maximum of timings (ms).
pub(crate) fn stats(mut ms: Vec<f64>) -> (f64, f64, f64) {
    ms.sort_by(f64::total_cmp);
    let median = ms[ms.len() / 2];
    (median, ms[0], ms[ms.len() - 1])
}

fn bench(json: bool, runs: usize) -> Result<()> {
    if runs < 5 {
        bail!("--runs must be at least 5 (got {runs}): medians of fewer runs are too noisy on this machine");
    }
    let print = |line: BenchLine| -> Result<()> {
        if json {
            say!("{}", serde_json::to_string(&line)?);
        } else {
            say!(
                "{:<22} median {:>8.2} ms  (min {:.2}, max {:.2}, {} runs{})",
                line.bench,
                line.median_ms,
                line.min_ms,
                line.max_ms,
                line.runs,
                line.frames.map(|f| format!(", {f} frames")).unwrap_or_default()
            );
        }
        Ok(())
    };
    // A full reference pick-and-place of a 55 x 55 square, corner 0 onto the opposite corner 3.
    let spec = ClothSpec::square(55);
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let mut sim = Sim::new(SimConfig::default(), &spec)?;
        let kp = keypoints::grid_keypoints(sim.cloth()).context("grid keypoints")?;
        let action = PickPlace::new(kp[0].xy(), kp[3].xy());
        let t = Instant::now();
        pick_and_place(&mut sim, &action, &PickPlaceConfig::default())?;
        times.push(t.elapsed().as_secs_f64() * 1000.0);
        last = Some(sim);
    }
    let sim = last.context("no run")?;
    let st = sim.stats();
    let (median, min, max) = stats(times);
    print(BenchLine {
        bench: "pick_and_place_55",
        median_ms: median,
        min_ms: min,
        max_ms: max,
        runs,
        frames: Some(st.frames),
        substeps: Some(st.substeps),
        ms_per_frame: Some(median / st.frames as f64),
        threads: 1,
    })?;
    // Rendering the folded cloth at 224 x 224.
    let mut renderer = Renderer::new(Camera::default());
    let mut frame = renderer.render(sim.cloth());
    let mut times = Vec::new();
    for _ in 0..runs.max(50) {
        let t = Instant::now();
        renderer.render_into(sim.cloth(), &mut frame);
        times.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    let (median, min, max) = stats(times);
    print(BenchLine {
        bench: "render_224",
        median_ms: median,
        min_ms: min,
        max_ms: max,
        runs: runs.max(50),
        frames: None,
        substeps: None,
        ms_per_frame: None,
        threads: 1,
    })?;
    Ok(())
}
