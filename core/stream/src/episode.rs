//! `EpisodeLog`: logs one episode to a Rerun recording, entity by entity
//! (see `paths`). The live observer and `replay` both drive it, so a
//! replayed archive looks exactly like the live run.
//!
//! Time: observation k (the view before action k) and action k are at
//! `step` k and at their simulated time on `sim_time`. The motion of a
//! pick-and-place is logged on `sim_time` only, at `motion_fps` frames per
//! simulated second, so the `step` timeline shows the states the policy
//! saw and the `sim_time` timeline shows the fold happening.

use foldsformer_sim::Camera;
use nalgebra::Vector3;
use rerun::RecordingStream;
use rerun::components::ViewCoordinates as Axes;

use crate::colour;
use crate::error::StreamError;
use crate::paths;

/// What the stream logs and how it colours it.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamConfig {
    /// Frames of the pick-and-place motion logged per simulated second
    /// (0: the states between actions only). Default 25.
    pub motion_fps: f64,
    /// Distance to the expert's particle shown fully red (m). Default 0.05.
    pub error_full_m: f32,
    /// Height shown fully yellow when there is no expert (m). Default 0.04.
    pub height_full_m: f32,
}

impl Default for StreamConfig {
    fn default() -> Self {
        Self { motion_fps: 25.0, error_full_m: 0.05, height_full_m: 0.04 }
    }
}

/// One attention map: name, columns, rows, row-major weights.
#[derive(Debug, Clone, Copy)]
pub struct Map<'a> {
    /// For example `block3/mean/cross/subgoal0`.
    pub name: &'a str,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Weights.
    pub values: &'a [f32],
}

/// An action to log.
#[derive(Debug, Clone, Copy)]
pub struct ActionView<'a> {
    /// Pick pixel (column, row), our convention: pixel centres at integers.
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// Pick point on the table (m).
    pub pick_m: [f32; 2],
    /// Place point on the table (m).
    pub place_m: [f32; 2],
    /// The grasped particle, `None` for a miss.
    pub grasped: Option<usize>,
    /// The depth the policy saw (m), for the heatmaps' background.
    pub observation_depth_m: &'a [f32],
    /// Pick and place heatmaps: probabilities, square, if the policy has them.
    pub heatmaps: [Option<&'a [f32]>; 2],
    /// Attention maps.
    pub attention: &'a [Map<'a>],
}

/// Logs one episode.
pub struct EpisodeLog {
    rec: RecordingStream,
    camera: Camera,
    config: StreamConfig,
    triangles: Vec<[u32; 3]>,
    radius_m: f32,
    expert: Vec<Vec<Vector3<f32>>>,
    next_motion_s: f64,
    /// Every entity goes under it (empty: at the root).
    prefix: String,
}

impl std::fmt::Debug for EpisodeLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpisodeLog").field("camera", &self.camera).field("config", &self.config).finish_non_exhaustive()
    }
}

fn err(what: &str) -> impl FnOnce(rerun::RecordingStreamError) -> StreamError + '_ {
    move |e| StreamError::Rerun { what: format!("logging {what}"), why: e.to_string() }
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The particles' colours: by distance to the same particle of
/// `reference` (the expert's cloth) when given, by height otherwise.
pub fn particle_colours(
    positions: &[Vector3<f32>],
    reference: Option<&[Vector3<f32>]>,
    config: &StreamConfig,
) -> Vec<[u8; 4]> {
    match reference.filter(|r| r.len() == positions.len()) {
        Some(r) => positions.iter().zip(r).map(|(p, q)| colour::error((p - q).norm(), config.error_full_m)).collect(),
        None => positions.iter().map(|p| colour::height(p.z, config.height_full_m)).collect(),
    }
}

/// Per-vertex normals of a triangle mesh (area-weighted, unit length).
fn normals(positions: &[Vector3<f32>], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut n = vec![Vector3::zeros(); positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        if a < positions.len() && b < positions.len() && c < positions.len() {
            let face = (positions[b] - positions[a]).cross(&(positions[c] - positions[a]));
            n[a] += face;
            n[b] += face;
            n[c] += face;
        }
    }
    n.iter().map(|v| v.try_normalize(1e-12).unwrap_or(Vector3::z()).into()).collect()
}

impl EpisodeLog {
    /// Logs into `rec` for an episode seen by `camera`, of a cloth with
    /// these triangles (particle indices) and particle spacing (m).
    pub fn new(
        rec: RecordingStream,
        camera: Camera,
        triangles: Vec<[u32; 3]>,
        spacing_m: f32,
        config: StreamConfig,
    ) -> Self {
        Self {
            rec,
            camera,
            config,
            triangles,
            radius_m: 0.35 * spacing_m,
            expert: Vec::new(),
            next_motion_s: 0.0,
            prefix: String::new(),
        }
    }

    /// The same, with every entity under `prefix/` (two episodes in one
    /// recording, on one step timeline: `compare --rerun`).
    pub fn with_prefix(mut self, prefix: &str) -> Self {
        self.prefix = prefix.trim_matches('/').to_string();
        self
    }

    /// Entity path `p` under the prefix, if any.
    fn path(&self, p: &str) -> String {
        if self.prefix.is_empty() { p.to_string() } else { format!("{}/{p}", self.prefix) }
    }

    /// The recording.
    pub fn recording(&self) -> &RecordingStream {
        &self.rec
    }

    /// The expert's particle positions after each step, to colour errors by.
    pub fn set_expert(&mut self, states: &[Vec<Vector3<f32>>]) {
        self.expert = states.to_vec();
    }

    /// The fixed things: the world's axes, the camera, and a first log line.
    pub fn begin(&self, title: &str) -> Result<(), StreamError> {
        let rec = &self.rec;
        rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP()).map_err(err("the world's axes"))?;
        // Our image is a mirror image of the table seen from above (columns
        // grow with x, rows with y, z is up), so no rotation places the
        // pinhole in 3-D (Rerun wants an isometry): `camera` holds the
        // pinhole for the image views, and the 3-D view gets the camera's
        // frustum as lines and the table it sees.
        let (h, half) = (self.camera.height_m, self.camera.height_m * (self.camera.fov_deg.to_radians() / 2.0).tan());
        let corners = [[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]];
        let apex = [0.0, 0.0, h];
        let mut lines: Vec<Vec<[f32; 3]>> = corners.iter().map(|c| vec![apex, *c]).collect();
        lines.push(corners.iter().chain(corners.first()).copied().collect());
        rec.log_static(
            self.path(paths::WORLD_CAMERA),
            &rerun::LineStrips3D::new(lines).with_colors([[120_u8, 120, 140, 255]]).with_radii([0.001_f32]),
        )
        .map_err(err("the camera's frustum"))?;
        rec.log_static(
            self.path(paths::TABLE),
            &rerun::Mesh3D::new(corners.iter().map(|c| [c[0], c[1], -0.001]))
                .with_triangle_indices([[0_u32, 1, 2], [0, 2, 3]])
                .with_vertex_normals([[0.0_f32, 0.0, 1.0]; 4])
                .with_albedo_factor([205_u8, 200, 190, 255]),
        )
        .map_err(err("the table"))?;
        let (f, c, w) = (self.camera.focal_px(), self.camera.center_px(), self.camera.width_px as f32);
        // Rerun puts pixel centres at +0.5; ours are at integers.
        rec.log_static(
            self.path(paths::CAMERA),
            &rerun::Pinhole::from_focal_length_and_resolution([f, f], [w, w])
                .with_principal_point([c + 0.5, c + 0.5])
                .with_camera_xyz(Axes::RDF)
                .with_image_plane_distance(0.15_f32),
        )
        .map_err(err("the camera"))?;
        rec.log_static(
            format!("{}/mean_distance_to_expert_mm", self.path(paths::METRICS)),
            &rerun::SeriesLines::new().with_names(["mean particle distance to the expert (mm)"]),
        )
        .map_err(err("series styles"))?;
        self.text(0, 0.0, rerun::TextLogLevel::INFO, title)
    }

    /// Sets `step`, and `sim_time` unless `t_s` is NaN (unknown: dataset
    /// trajectories keep no times).
    fn at(&self, step: usize, t_s: f64) {
        self.rec.reset_time();
        self.rec.set_time_sequence(paths::STEP, step as i64);
        if t_s.is_finite() {
            self.rec.set_time(paths::SIM_TIME, std::time::Duration::from_secs_f64(t_s.max(0.0)));
        }
    }

    fn at_motion(&self, t_s: f64) {
        self.rec.reset_time();
        self.rec.set_time(paths::SIM_TIME, std::time::Duration::from_secs_f64(t_s.max(0.0)));
    }

    /// A log line at `step`.
    pub fn text(&self, step: usize, t_s: f64, level: &str, text: &str) -> Result<(), StreamError> {
        self.at(step, t_s);
        self.rec.log(self.path(paths::LOG), &rerun::TextLog::new(text).with_level(level)).map_err(err("the log"))
    }

    /// A scalar `metrics/NAME` at `step`.
    pub fn metric(&self, step: usize, t_s: f64, name: &str, value: f64) -> Result<(), StreamError> {
        self.at(step, t_s);
        self.rec
            .log(format!("{}/{name}", self.path(paths::METRICS)), &rerun::Scalars::single(value))
            .map_err(err("a metric"))
    }

    /// The cloth: particles coloured by distance to `reference` (or by
    /// height), and the mesh.
    fn cloth(&self, positions: &[Vector3<f32>], reference: Option<&[Vector3<f32>]>) -> Result<(), StreamError> {
        let colours = particle_colours(positions, reference, &self.config);
        let points: Vec<[f32; 3]> = positions.iter().map(|p| [p.x, p.y, p.z]).collect();
        self.rec
            .log(
                self.path(paths::PARTICLES),
                &rerun::Points3D::new(points.iter().copied())
                    .with_radii([self.radius_m])
                    .with_colors(colours.iter().copied()),
            )
            .map_err(err("the particles"))?;
        if !self.triangles.is_empty() {
            self.rec
                .log(
                    self.path(paths::MESH),
                    &rerun::Mesh3D::new(points)
                        .with_triangle_indices(self.triangles.iter().copied())
                        .with_vertex_normals(normals(positions, &self.triangles))
                        .with_vertex_colors(colours)
                        .with_face_rendering(rerun::components::MeshFaceRendering::DoubleSided),
                )
                .map_err(err("the mesh"))?;
        }
        Ok(())
    }

    /// Observation `index` (the state after `index` actions) at `t_s`.
    pub fn observation(
        &mut self,
        index: usize,
        t_s: f64,
        depth_m: &[f32],
        positions: &[Vector3<f32>],
    ) -> Result<(), StreamError> {
        self.at(index, t_s);
        let w = self.camera.width_px;
        if depth_m.len() == (w * w) as usize {
            let h = self.camera.height_m;
            self.rec
                .log(
                    self.path(paths::DEPTH),
                    &rerun::DepthImage::from_data_type_and_bytes(
                        f32_bytes(depth_m),
                        [w, w],
                        rerun::ChannelDatatype::F32,
                    )
                    .with_meter(1.0_f32)
                    .with_depth_range([f64::from(h) - 0.06, f64::from(h)])
                    .with_colormap(rerun::components::Colormap::Viridis),
                )
                .map_err(err("the depth image"))?;
        }
        // The previous action's arrows and heatmaps belong to the previous step.
        for p in [self.path(paths::CAMERA_ACTIONS), self.path(paths::WORLD_ACTIONS), self.path(paths::PICKER)] {
            self.rec.log(p, &rerun::Clear::flat()).map_err(err("a clear"))?;
        }
        let reference = match index {
            _ if self.expert.is_empty() => None,
            0 => Some(positions),
            k => self.expert.get(k - 1).map(Vec::as_slice),
        };
        self.cloth(positions, reference)?;
        if let Some(r) = reference.filter(|r| r.len() == positions.len() && !r.is_empty()) {
            let mean_m = positions.iter().zip(r).map(|(p, q)| f64::from((p - q).norm())).sum::<f64>() / r.len() as f64;
            self.metric(index, t_s, "mean_distance_to_expert_mm", mean_m * 1000.0)?;
        }
        self.next_motion_s = t_s;
        Ok(())
    }

    /// Action `step`, decided at `t_s` from observation `step`.
    pub fn action(&mut self, step: usize, t_s: f64, a: &ActionView<'_>) -> Result<(), StreamError> {
        self.at(step, t_s);
        let [pu, pv] = a.pick_px;
        let [qu, qv] = a.place_px;
        let label = format!("step {}", step + 1);
        self.rec
            .log(
                self.path(paths::CAMERA_ACTIONS),
                &rerun::Arrows2D::from_vectors([[qu - pu, qv - pv]])
                    .with_origins([[pu + 0.5, pv + 0.5]])
                    .with_labels([label.clone()])
                    .with_colors([[255_u8, 80, 40, 255]])
                    .with_radii([1.5_f32])
                    .with_draw_order(20.0_f32),
            )
            .map_err(err("the pixel action"))?;
        let z = 0.01_f32;
        self.rec
            .log(
                self.path(paths::WORLD_ACTIONS),
                &rerun::Arrows3D::from_vectors([[a.place_m[0] - a.pick_m[0], a.place_m[1] - a.pick_m[1], 0.0]])
                    .with_origins([[a.pick_m[0], a.pick_m[1], z]])
                    .with_labels([label])
                    .with_colors([[255_u8, 80, 40, 255]])
                    .with_radii([0.004_f32]),
            )
            .map_err(err("the table action"))?;
        let w = self.camera.width_px;
        let background = (a.observation_depth_m.len() == (w * w) as usize).then(|| f32_bytes(a.observation_depth_m));
        for (k, (path, map)) in
            [self.path(paths::PICK_HEATMAP), self.path(paths::PLACE_HEATMAP)].into_iter().zip(a.heatmaps).enumerate()
        {
            let Some(map) = map else { continue };
            let side = (map.len() as f64).sqrt().round() as u32;
            if (side * side) as usize != map.len() || side == 0 {
                continue;
            }
            let peak = map.iter().copied().fold(0.0_f32, f32::max);
            let rgba: Vec<u8> = map.iter().flat_map(|&v| colour::heat(v, peak)).collect();
            self.rec
                .log(path.as_str(), &rerun::Image::from_rgba32(rgba, [side, side]).with_draw_order(10.0_f32))
                .map_err(err("a heatmap"))?;
            if let Some(bytes) = &background {
                let h = self.camera.height_m;
                self.rec
                    .log(
                        format!("{path}/observation"),
                        &rerun::DepthImage::from_data_type_and_bytes(
                            bytes.clone(),
                            [w, w],
                            rerun::ChannelDatatype::F32,
                        )
                        .with_meter(1.0_f32)
                        .with_depth_range([f64::from(h) - 0.06, f64::from(h)])
                        .with_colormap(rerun::components::Colormap::Grayscale)
                        .with_draw_order(0.0_f32),
                    )
                    .map_err(err("a heatmap's background"))?;
            }
            let [u, v] = if k == 0 { a.pick_px } else { a.place_px };
            let s = side as f32 / w as f32;
            self.rec
                .log(
                    format!("{path}/choice"),
                    &rerun::Points2D::new([[(u + 0.5) * s, (v + 0.5) * s]])
                        .with_radii([2.0_f32])
                        .with_colors([[0_u8, 255, 255, 255]])
                        .with_draw_order(30.0_f32),
                )
                .map_err(err("a heatmap's choice"))?;
        }
        self.attention(a.attention)?;
        let what = match a.grasped {
            Some(p) => format!("grasped particle {p}"),
            None => "missed the cloth".into(),
        };
        self.text(
            step,
            t_s,
            if a.grasped.is_some() { rerun::TextLogLevel::INFO } else { rerun::TextLogLevel::WARN },
            &format!(
                "step {}: pick ({pu:.0}, {pv:.0}) -> place ({qu:.0}, {qv:.0}) px, table ({:.3}, {:.3}) -> ({:.3}, {:.3}) m, {what}",
                step + 1,
                a.pick_m[0],
                a.pick_m[1],
                a.place_m[0],
                a.place_m[1]
            ),
        )?;
        self.next_motion_s = t_s;
        Ok(())
    }

    /// Attention maps, each at `policy/attention/NAME`, and all of them
    /// as one mosaic at `policy/attention` (a row per name prefix, 1 px
    /// gaps), each map scaled to its own peak.
    fn attention(&self, maps: &[Map<'_>]) -> Result<(), StreamError> {
        if maps.is_empty() {
            return Ok(());
        }
        let (mw, mh) =
            (maps.iter().map(|m| m.width).max().unwrap_or(0), maps.iter().map(|m| m.height).max().unwrap_or(0));
        // A row per name prefix (`block2/mean/cross`), in order of appearance.
        let mut rows: Vec<&str> = Vec::new();
        let mut per_row: Vec<u32> = Vec::new();
        let mut place = Vec::with_capacity(maps.len());
        for m in maps {
            let p = m.name.rsplit_once('/').map_or("", |(p, _)| p);
            let r = rows.iter().position(|q| *q == p).unwrap_or_else(|| {
                rows.push(p);
                per_row.push(0);
                rows.len() - 1
            });
            place.push((r as u32, per_row[r]));
            per_row[r] += 1;
        }
        let cols = per_row.iter().copied().max().unwrap_or(1).max(1);
        let (w, h) = (cols * (mw + 1), rows.len() as u32 * (mh + 1));
        let mut mosaic = vec![0_u8; (w * h * 4) as usize];
        for (m, &(row, col)) in maps.iter().zip(&place) {
            if m.values.len() != (m.width * m.height) as usize {
                continue;
            }
            let peak = m.values.iter().copied().fold(0.0_f32, f32::max);
            let rgba: Vec<u8> = m.values.iter().flat_map(|&v| colour::attention(v, peak)).collect();
            let (x0, y0) = (col * (mw + 1), row * (mh + 1));
            for y in 0..m.height {
                for x in 0..m.width {
                    let (src, dst) = (((y * m.width + x) * 4) as usize, (((y0 + y) * w + x0 + x) * 4) as usize);
                    mosaic[dst..dst + 4].copy_from_slice(&rgba[src..src + 4]);
                }
            }
            self.rec
                .log(
                    format!("{}/{}", self.path(paths::ATTENTION), m.name),
                    &rerun::Image::from_rgba32(rgba, [m.width, m.height]),
                )
                .map_err(err("an attention map"))?;
        }
        self.rec
            .log(self.path(paths::ATTENTION), &rerun::Image::from_rgba32(mosaic, [w, h]))
            .map_err(err("the attention mosaic"))
    }

    /// A frame of the motion during action `step` at `t_s`: logged when
    /// at least 1 / `motion_fps` simulated seconds passed since the last.
    pub fn motion(
        &mut self,
        step: usize,
        t_s: f64,
        positions: &[Vector3<f32>],
        picker_m: Vector3<f32>,
        holding: bool,
    ) -> Result<(), StreamError> {
        if self.config.motion_fps <= 0.0 || t_s + 1e-9 < self.next_motion_s + 1.0 / self.config.motion_fps {
            return Ok(());
        }
        self.next_motion_s = t_s;
        self.at_motion(t_s);
        // During action k, the particles are compared with where the
        // expert's cloth is after its action k.
        let reference = self.expert.get(step).map(Vec::as_slice);
        self.cloth(positions, reference)?;
        let colour = if holding { [255_u8, 60, 60, 255] } else { [160, 160, 160, 255] };
        self.rec
            .log(
                self.path(paths::PICKER),
                &rerun::Points3D::new([[picker_m.x, picker_m.y, picker_m.z]])
                    .with_radii([0.008_f32])
                    .with_colors([colour]),
            )
            .map_err(err("the picker"))
    }
}
