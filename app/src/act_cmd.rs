//! `foldsformer act`: one decision on a real depth capture. The capture is
//! turned into the network's view (`foldsformer_lab::capture`), the policy
//! chooses, and the pick and place come back as pixels of the capture and
//! points in its camera frame (and a robot's base frame, given one).
//! docs/ROBOT.md.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Args;
use foldsformer_lab::policies::Learned;
use foldsformer_lab::{Capture, CapturePolicy, TablePlane};
use foldsformer_record::archive::RunInfo;
use foldsformer_record::capture::{Calibration, DepthImage};
use foldsformer_sim::{Intrinsics, Task};
use nalgebra::Isometry3;

/// The task of `act` and `serve` when none is given.
pub const DEFAULT_TASK: Task = Task::AllCornersInward;

/// Where the capture comes from and how to read it.
#[derive(Debug, Args)]
pub struct CaptureArgs {
    /// The depth capture: a 16-bit PNG (millimetres, or --depth-scale-m) or a .npy (float32 metres).
    #[arg(long, required_unless_present = "bag")]
    pub depth: Option<PathBuf>,
    /// A ROS 2 bag (.mcap) holding the depth image and its camera info (--depth-topic, --info-topic).
    #[arg(long, conflicts_with = "depth")]
    pub bag: Option<PathBuf>,
    /// The bag's depth topic (sensor_msgs/msg/Image, 16UC1 in mm or 32FC1 in m) [default: the only one].
    #[arg(long, requires = "bag")]
    pub depth_topic: Option<String>,
    /// The bag's camera info topic (sensor_msgs/msg/CameraInfo) [default: the only one].
    #[arg(long, requires = "bag")]
    pub info_topic: Option<String>,
    /// Which depth message of the bag (0-based, in log time order).
    #[arg(long, default_value_t = 0, requires = "bag")]
    pub bag_index: usize,
    /// The camera's intrinsics in pixels: FX,FY,CX,CY.
    #[arg(long, conflicts_with = "calibration")]
    pub intrinsics: Option<String>,
    /// A calibration file (JSON: intrinsics, and optionally the table plane and a robot's base frame; docs/ROBOT.md).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// The cloth's mask: a PNG or .npy of the capture's size, non-zero on the cloth.
    #[arg(long, required_unless_present = "colour")]
    pub mask: Option<PathBuf>,
    /// Instead of --mask: a colour image aligned to the depth, the cloth found by its colour against
    /// the table's (docs/ROBOT.md#the-mask-from-a-colour-image).
    #[arg(long, conflicts_with = "mask")]
    pub colour: Option<PathBuf>,
    /// How far a cloth pixel's colour lies from the table's (Euclidean, RGB 0 to 255 a channel).
    #[arg(long, default_value_t = 60.0, requires = "colour")]
    pub colour_threshold: f64,
    /// Metres per unit of a 16-bit depth image [default: the calibration's, or 0.001].
    #[arg(long)]
    pub depth_scale_m: Option<f64>,
}

/// A capture read from its files.
pub struct ReadCapture {
    /// The intrinsics.
    pub intrinsics: Intrinsics,
    /// The depth (m).
    pub depth: DepthImage,
    /// The mask.
    pub mask: Vec<bool>,
    /// The calibration file, if one was given.
    pub calibration: Option<Calibration>,
    /// Where it came from, for messages.
    pub source: String,
    /// Where the mask came from, for messages.
    pub mask_source: String,
}

/// Parses `--intrinsics FX,FY,CX,CY` for an image of `width` x `height`.
pub fn parse_intrinsics(text: &str, width_px: u32, height_px: u32) -> Result<Intrinsics> {
    let v: Vec<f64> = text.split(',').map(|s| s.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| {
        anyhow::anyhow!("--intrinsics {text}: give four numbers of pixels, FX,FY,CX,CY (for example 615,615,320,240)")
    })?;
    let [fx, fy, cx, cy] = v[..] else {
        bail!("--intrinsics {text}: give four numbers, FX,FY,CX,CY (pixels), not {}", v.len());
    };
    let k = Intrinsics { width_px, height_px, fx, fy, cx, cy };
    k.check().with_context(|| format!("--intrinsics {text}"))?;
    Ok(k)
}

impl CaptureArgs {
    /// Reads the capture, its mask and its camera, checked against each other.
    pub fn read(&self) -> Result<ReadCapture> {
        let calibration = match &self.calibration {
            Some(p) => Some(foldsformer_record::capture::read_calibration(p).context("--calibration")?),
            None => None,
        };
        let scale = self.depth_scale_m.or(calibration.as_ref().and_then(|c| c.depth_scale_m)).unwrap_or(0.001);
        if !(scale.is_finite() && scale > 0.0) {
            bail!("--depth-scale-m {scale}: give the metres of one unit of the depth image (0.001 for millimetres)");
        }
        let (depth, bag_intrinsics, source) = match (&self.depth, &self.bag) {
            (Some(path), _) => {
                let d = foldsformer_record::capture::read_depth(path, scale).context("--depth")?;
                (d, None, path.display().to_string())
            }
            (None, Some(bag)) => {
                let shot = foldsformer_record::ros2::read_depth_bag(
                    bag,
                    self.depth_topic.as_deref(),
                    self.info_topic.as_deref(),
                    self.bag_index,
                )
                .context("--bag")?;
                let source = format!("{} ({} message {})", bag.display(), shot.depth_topic, self.bag_index);
                if shot.distorted {
                    eprintln!(
                        "warning: {} has distortion coefficients, which act does not apply: record the rectified \
                         depth stream",
                        shot.info_topic
                    );
                }
                (shot.depth, Some(shot.intrinsics), source)
            }
            (None, None) => bail!("give the capture: --depth FILE or --bag FILE.mcap"),
        };
        let (w, h) = (depth.width_px, depth.height_px);
        let intrinsics = match (&self.intrinsics, &calibration, bag_intrinsics) {
            (Some(text), _, _) => parse_intrinsics(text, w, h)?,
            (None, Some(c), _) => {
                if (c.width, c.height) != (w, h) {
                    bail!(
                        "--calibration is for {} x {} images, the capture {} is {w} x {h}: give the calibration of \
                         this camera and resolution",
                        c.width,
                        c.height,
                        source
                    );
                }
                c.intrinsics()
            }
            (None, None, Some(k)) => k,
            (None, None, None) => {
                bail!("give the camera: --intrinsics FX,FY,CX,CY (pixels) or --calibration FILE.json")
            }
        };
        let (flag, file) = match (&self.mask, &self.colour) {
            (Some(m), _) => ("--mask", m),
            (None, Some(c)) => ("--colour", c),
            (None, None) => {
                bail!("give the cloth: --mask FILE, or --colour FILE (a colour image aligned to the depth)")
            }
        };
        let (mw, mh, mask) = if self.mask.is_some() {
            foldsformer_record::capture::read_mask(file).context("--mask")?
        } else {
            let img = image::open(file)
                .with_context(|| format!("--colour {}: not a readable image", file.display()))?
                .to_rgb8();
            let (cw, ch) = img.dimensions();
            let mask = if (cw, ch) == (w, h) {
                foldsformer_lab::mask_from_colour(img.as_raw(), cw, ch, self.colour_threshold)
                    .with_context(|| format!("--colour {}", file.display()))?
            } else {
                Vec::new()
            };
            (cw, ch, mask)
        };
        if (mw, mh) != (w, h) {
            bail!(
                "{flag} {}: it is {mw} x {mh}, the capture {source} is {w} x {h}; it must be the depth image's size \
                 (aligned to it)",
                file.display()
            );
        }
        let mask_source = format!("{flag} {}", file.display());
        Ok(ReadCapture { intrinsics, depth, mask, calibration, source, mask_source })
    }
}

/// The policy side of `act` and `serve`: the checkpoint and the demonstration.
#[derive(Debug, Args)]
pub struct PolicyArgs {
    /// The task [default: the demonstration's, or all-corners-inward].
    #[arg(long)]
    pub task: Option<Task>,
    /// The general demonstration [default: demos/TASK].
    #[arg(long)]
    pub demo: Option<PathBuf>,
    /// A checkpoint: a run folder of `foldsformer train` [default: demos/model].
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
}

impl PolicyArgs {
    /// The checkpoint's folder.
    pub fn checkpoint(&self) -> PathBuf {
        self.checkpoint.clone().unwrap_or_else(|| PathBuf::from(crate::run_cmd::SHIPPED_MODEL))
    }

    /// The network, shared, and its name.
    pub fn load_model(&self) -> Result<(Arc<foldsformer_policy::Foldsformer>, String)> {
        let ckpt = self.checkpoint();
        let (model, files) = foldsformer_record::checkpoint::load_model(&ckpt).with_context(|| {
            format!(
                "--checkpoint {}{}",
                ckpt.display(),
                if self.checkpoint.is_none() { " (the shipped model; run from the repository's root)" } else { "" }
            )
        })?;
        let name = crate::eval_cmd::learned_name(
            &ckpt.display().to_string(),
            &files.state.weights_digest,
            foldsformer_lab::Reading::default(),
        );
        Ok((Arc::new(model), name))
    }

    /// The demonstration of `task` (this one's, or `--demo`'s task), and its folder.
    pub fn demo(&self, task: Option<Task>) -> Result<(foldsformer_lab::Demonstration, PathBuf)> {
        match (task.or(self.task), &self.demo) {
            (Some(t), demo) => crate::eval_cmd::read_task_demo(t, demo.as_deref()),
            (None, Some(dir)) => {
                let demo = foldsformer_record::read_demo(dir).with_context(|| format!("--demo {}", dir.display()))?;
                Ok((demo, dir.clone()))
            }
            (None, None) => crate::eval_cmd::read_task_demo(DEFAULT_TASK, None),
        }
    }
}

#[derive(Debug, Args)]
pub struct ActArgs {
    #[command(flatten)]
    capture: CaptureArgs,
    #[command(flatten)]
    policy: PolicyArgs,
    /// The step of the task, counted from 1.
    #[arg(long, default_value_t = 1)]
    step: usize,
    /// Which views of the capture's network view the network reads (as `eval --views`): `one`
    /// (the paper's) or ours. `quarter` and `canonical` choose their motion on step 1's view
    /// and keep it, so `act`, one step a call, takes them at step 1 only (`serve` keeps them).
    #[arg(long, default_value = "one")]
    views: foldsformer_lab::Views,
    /// Print the answer as one JSON object (what `serve` answers).
    #[arg(long)]
    json: bool,
    /// Writes pick_heatmap.png and place_heatmap.png here: each heatmap over the capture, as the
    /// capture's pixels see the network's view, with the chosen pixel marked.
    #[arg(long)]
    heatmaps: Option<PathBuf>,
    /// The MCAP archive of the decision: the capture, the network's view, the heatmaps and the action.
    #[command(flatten)]
    archive: crate::recording::ArchiveArgs,
}

/// The robot's base frame of a calibration, if it has one.
pub fn base_from_camera(cal: Option<&Calibration>) -> Result<Option<Isometry3<f64>>> {
    cal.and_then(|c| c.base_from_camera.as_ref())
        .map(foldsformer_lab::capture::isometry_of)
        .transpose()
        .context("--calibration")
}

pub fn run(args: ActArgs) -> Result<()> {
    if args.step > 1 && args.views.keeps_a_motion() {
        bail!(
            "--views {}: its motion is chosen on step 1's view and kept, and act makes one step a call: \
             give --step 1, use `serve` (it keeps a client's motion), or leave --views out",
            args.views
        );
    }
    let shot = args.capture.read()?;
    let (model, name) = args.policy.load_model()?;
    let (demo, demo_dir) = args.policy.demo(None)?;
    let mut learned = Learned::new(model, name.clone());
    learned.set_reading(foldsformer_lab::Reading { views: args.views, ..foldsformer_lab::Reading::default() });
    let mut policy = CapturePolicy::new(learned, demo);
    let capture = Capture { intrinsics: shot.intrinsics, depth_m: &shot.depth.depth_m, mask: &shot.mask };
    let plane: Option<TablePlane> = shot.calibration.as_ref().and_then(|c| c.table_plane);
    let base = base_from_camera(shot.calibration.as_ref())?;
    let (answer, view, decision) = policy
        .act(&capture, args.step, plane, None, base.as_ref())
        .with_context(|| format!("act on {} ({})", shot.source, shot.mask_source))?;
    let task = policy.demo.task;
    let run_id = crate::recording::run_id("act", task.name());
    let archived = match &args.archive.dir(&run_id) {
        Some(dir) => {
            let path = dir.join(format!("{}.mcap", task.name()));
            let info = RunInfo {
                command: "act".into(),
                task: Some(task.name().into()),
                cloth: String::new(),
                seed: 0,
                policy: name.clone(),
                checkpoint: None,
                program_version: env!("CARGO_PKG_VERSION").into(),
                extra: [
                    ("run_id".to_string(), run_id.clone()),
                    ("demonstration".to_string(), demo_dir.display().to_string()),
                    ("capture".to_string(), shot.source.clone()),
                    ("step".to_string(), args.step.to_string()),
                ]
                .into(),
            };
            foldsformer_record::archive::write_act(
                &path,
                &info,
                &shot.intrinsics,
                &shot.depth.depth_m,
                &shot.mask,
                &view,
                &decision,
                &answer,
            )?;
            Some(path)
        }
        None => None,
    };
    if let Some(dir) = &args.heatmaps {
        write_heatmaps(dir, &shot, &view, &decision, &answer)?;
    }
    if args.json {
        say!("{}", serde_json::to_string(&answer)?);
        return Ok(());
    }
    say!(
        "{run_id}: {task} step {} of {} by {name} on {} ({} x {} px)",
        answer.step,
        answer.steps,
        shot.source,
        shot.intrinsics.width_px,
        shot.intrinsics.height_px
    );
    let n = answer.table_plane.normal;
    say!(
        "  table plane: camera {:.3} m above it, normal ({:.3}, {:.3}, {:.3}) in the camera frame ({})",
        answer.table_plane.height_m,
        n[0],
        n[1],
        n[2],
        if plane.is_some() { "the calibration's" } else { "fitted" }
    );
    say!(
        "  cloth: {} points reprojected into the network's {} px view, {} pixels filled",
        answer.cloth_points,
        view.camera.width_px,
        answer.filled_px
    );
    for (what, p, b) in [("pick", &answer.pick, answer.pick_base_m), ("place", &answer.place, answer.place_base_m)] {
        say!(
            "  {what:5}: capture px ({:.1}, {:.1}), camera ({:.4}, {:.4}, {:.4}) m{}",
            p.capture_px[0],
            p.capture_px[1],
            p.camera_m[0],
            p.camera_m[1],
            p.camera_m[2],
            b.map_or(String::new(), |b| format!(", base ({:.4}, {:.4}, {:.4}) m", b[0], b[1], b[2]))
        );
    }
    say!(
        "  confidence: pick {:.2}, place {:.2} (the heatmaps' peaks)",
        answer.pick_confidence,
        answer.place_confidence
    );
    say!(
        "  time: preprocessing {:.1} ms, policy {:.1} ms, in all {:.1} ms",
        answer.preprocess_ms,
        answer.policy_ms,
        answer.total_ms
    );
    if let Some(dir) = &args.heatmaps {
        say!("  heatmaps: {}", dir.display());
    }
    if let Some(p) = archived {
        say!("  archive: {}", p.display());
    }
    Ok(())
}

/// `--heatmaps DIR`: each heatmap over the capture's depth (grey, near
/// light, the cloth tinted blue), the chosen pixel ringed.
fn write_heatmaps(
    dir: &std::path::Path,
    shot: &ReadCapture,
    view: &foldsformer_lab::Rectified,
    decision: &foldsformer_lab::Decision,
    answer: &foldsformer_lab::CaptureAnswer,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("--heatmaps {}", dir.display()))?;
    let (w, h) = (shot.intrinsics.width_px, shot.intrinsics.height_px);
    let depth = &shot.depth.depth_m;
    let (lo, hi) = depth.iter().filter(|d| **d > 0.0).fold((f32::INFINITY, 0.0f32), |(l, h), &d| (l.min(d), h.max(d)));
    let span = (hi - lo).max(1e-3);
    let d = &decision.diagnostics;
    for (name, map, px) in [
        ("pick_heatmap.png", &d.pick_heatmap, answer.pick_px),
        ("place_heatmap.png", &d.place_heatmap, answer.place_px),
    ] {
        let Some(map) = map else { continue };
        let peak = map.iter().copied().fold(0.0, f32::max);
        let seen = view.to_capture(map, depth);
        let mut img = image::RgbImage::new(w, h);
        for (i, p) in img.pixels_mut().enumerate() {
            let g = if depth[i] > 0.0 { 50.0 + 170.0 * ((hi - depth[i]) / span).clamp(0.0, 1.0) } else { 0.0 };
            // The cloth tinted blue, so that it shows on a tilted table.
            let base = if shot.mask[i] { [g * 0.55, g * 0.75, g] } else { [g, g, g] };
            let [r, gg, b, a] = seen[i].map_or([0, 0, 0, 0], |v| foldsformer_lab::colour::heat(v, peak));
            let t = f32::from(a) / 255.0;
            let heat = [r, gg, b];
            p.0 = std::array::from_fn(|ch| (base[ch] * (1.0 - t) + f32::from(heat[ch]) * t).round() as u8);
        }
        // A ring of 8 px around the chosen pixel.
        for k in 0..360 {
            let a = (k as f64).to_radians();
            let (u, v) = ((px[0] + 8.0 * a.cos()).round(), (px[1] + 8.0 * a.sin()).round());
            if u >= 0.0 && v >= 0.0 && (u as u32) < w && (v as u32) < h {
                img.put_pixel(u as u32, v as u32, image::Rgb([0, 220, 255]));
            }
        }
        let path = dir.join(name);
        img.save(&path).with_context(|| format!("--heatmaps: cannot write {}", path.display()))?;
    }
    Ok(())
}

/// `bench act`: medians of the preprocessing and the policy on a synthetic
/// RealSense capture of `task`'s demonstration cloth.
pub fn bench(runs: usize, task: Task) -> Result<()> {
    if runs < 5 {
        bail!("--runs {runs}: give at least 5");
    }
    let args = crate::capture_sim::ShotArgs {
        task,
        cloth: None,
        rotate_deg: 20.0,
        steps: 0,
        height_m: 0.8,
        tilt_deg: 8.0,
        tilt_towards_deg: 30.0,
        noise_mm: 2.0,
        holes_percent: 3.0,
        seed: 0,
    };
    let shot = crate::capture_sim::Shot { args, intrinsics: Intrinsics::realsense_640x480() };
    let made = crate::capture_sim::make(&shot)?;
    let policy_args = PolicyArgs { task: Some(task), demo: None, checkpoint: None };
    let (model, name) = policy_args.load_model()?;
    let (demo, _) = policy_args.demo(None)?;
    let mut policy = CapturePolicy::new(Learned::new(model, name), demo);
    let capture = Capture { intrinsics: shot.intrinsics, depth_m: &made.depth.depth_m, mask: &made.mask };
    let (mut pre, mut pol, mut total) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=runs {
        let (answer, _, _) = policy.act(&capture, 1, None, None, None)?;
        // The first run warms up (the demonstration's encoding).
        if k > 0 {
            pre.push(answer.preprocess_ms);
            pol.push(answer.policy_ms);
            total.push(answer.total_ms);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (pre, pol, total) = (median(&mut pre), median(&mut pol), median(&mut total));
    say!(
        "act on a 640 x 480 capture ({task}, {} cloth points): preprocessing {pre:.1} ms, policy {pol:.1} ms, all {total:.1} ms, \
         so {:.1} ms over the policy's own time (medians of {runs})",
        made.mask.iter().filter(|&&m| m).count(),
        total - pol
    );
    Ok(())
}
