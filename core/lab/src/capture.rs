//! From a real depth capture to the network's view, and back.
//!
//! The policy was trained on the simulator's camera: 224 x 224, straight
//! down from 0.65 m over the table, 45 degrees of field of view. A depth
//! camera on a robot sees the table from anywhere, tilted, at its own
//! resolution. `rectify` turns its capture into the view the network knows:
//!
//! 1. **The table plane**: fitted by RANSAC to the pixels outside the cloth
//!    mask, then refined by least squares on its inliers (`fit_table`), or
//!    given by a calibration.
//! 2. **The table frame** (`table_frame`): z up from the table towards the
//!    camera, x along the capture's image x axis laid on the table, y = z x
//!    x, the origin under the cloth's centre (the centroid of its area on the
//!    table). This frame plays the simulator's world: the network's virtual
//!    camera sits 0.65 m above its origin looking down, and its image is what
//!    the simulator would render of that cloth (like the simulator's camera,
//!    it shows the table with its y axis down the image, so it is the mirror
//!    image of a camera's picture; the network was trained on that).
//! 3. **Reprojection**: every cloth pixel with a depth reading becomes a
//!    point; its height above the table and its place on it give its pixel
//!    in the virtual view, where the points of one pixel are averaged. Small
//!    holes (a pixel with no point but at least 5 of its 8 neighbours with
//!    one) are filled from their neighbours, pass after pass; then one 3 x 3
//!    mean over the cloth smooths the sensor's noise. The table reads the
//!    camera's height exactly, as in the simulator.
//! 4. **Back to the capture** (`Rectified::point`): a pixel of the virtual
//!    view, at the height the view holds there, is a point of the table
//!    frame, hence of the capture's camera frame, hence a pixel of the
//!    capture: the exact inverse of the projection of step 3.
//!
//! Depth is z-depth along the capture camera's optical axis (m), as depth
//! cameras report it; 0 or a non-finite value is a pixel with no reading.

use foldsformer_sim::{Camera, Intrinsics};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::LabError;

/// A depth capture of a cloth on a table.
#[derive(Debug, Clone, Copy)]
pub struct Capture<'a> {
    /// The camera's intrinsics.
    pub intrinsics: Intrinsics,
    /// z-depth (m), row-major, width x height; 0 or non-finite: no reading.
    pub depth_m: &'a [f32],
    /// Which pixels show the cloth, same layout.
    pub mask: &'a [bool],
}

/// The table's plane in a capture's camera frame: a point `p` (m) lies at
/// height `normal . p + height_m` above the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TablePlane {
    /// Unit normal, pointing from the table towards the camera.
    pub normal: [f64; 3],
    /// The camera's height above the table (m): positive.
    pub height_m: f64,
}

impl TablePlane {
    /// The plane, checked (a unit normal is made of any non-zero one) and
    /// oriented so the camera is above it.
    pub fn new(normal: [f64; 3], height_m: f64) -> Result<Self, LabError> {
        let n = Vector3::from(normal);
        let len = n.norm();
        if !len.is_finite() || len < 1e-9 || !height_m.is_finite() {
            return Err(capture_error(
                "the table plane",
                format!("normal {normal:?} and height {height_m} m: give a non-zero normal and a finite height"),
            ));
        }
        let (n, h) = (n / len, height_m / len);
        let (n, h) = if h < 0.0 { (-n, -h) } else { (n, h) };
        if h < 0.05 {
            return Err(capture_error(
                "the table plane",
                format!("the camera is {:.3} m from the table plane: it must be above the table", h),
            ));
        }
        Ok(Self { normal: n.into(), height_m: h })
    }
}

/// How a capture is turned into the network's view. Defaults in brackets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CaptureConfig {
    /// RANSAC hypotheses for the table plane [256].
    pub ransac_iterations: usize,
    /// A table point within this distance of a hypothesis counts for it (m) [0.006: three times a
    /// RealSense's noise at 0.8 m].
    pub ransac_inlier_m: f64,
    /// Table pixels each hypothesis is scored on, spread over the image [4000].
    pub ransac_points: usize,
    /// The RANSAC's seed: the same capture gives the same plane [0].
    pub seed: u64,
    /// Passes of hole filling in the network's view [3]: a hole of up to about twice this many
    /// pixels across is filled.
    pub fill_passes: usize,
    /// Passes of a 3 x 3 mean over the cloth in the network's view [1]; 0 keeps each pixel's mean
    /// of its own points.
    pub smooth_passes: usize,
    /// A cloth pixel this close to the image's edge means the cloth is cut by it (px) [2].
    pub edge_margin_px: u32,
    /// Fewest cloth pixels with a depth reading [200].
    pub min_cloth_px: usize,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self {
            ransac_iterations: 256,
            ransac_inlier_m: 0.006,
            ransac_points: 4000,
            seed: 0,
            fill_passes: 3,
            smooth_passes: 1,
            edge_margin_px: 2,
            min_cloth_px: 200,
        }
    }
}

/// A capture as the network sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Rectified {
    /// The network's virtual camera (the simulator's).
    pub camera: Camera,
    /// Its depth image (m), row-major, `camera.width_px` square: the table reads `camera.height_m`.
    pub depth_m: Vec<f32>,
    /// Its cloth mask.
    pub mask: Vec<bool>,
    /// The table plane in the capture's camera frame.
    pub plane: TablePlane,
    /// The table frame (the simulator's world of this view): capture-camera points from table points.
    pub camera_from_table: Isometry3<f64>,
    /// The capture's intrinsics.
    pub intrinsics: Intrinsics,
    /// Cloth pixels of the capture with a reading, reprojected.
    pub cloth_points: usize,
    /// Cloth pixels of the view filled from their neighbours (no point fell in them).
    pub filled_px: usize,
}

/// A pixel of the network's view, everywhere it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CapturePoint {
    /// In the network's view (column, row; px).
    pub view_px: [f32; 2],
    /// In the table frame (m): on the table, or on the cloth's surface.
    pub table_m: [f64; 3],
    /// In the capture's camera frame (m; OpenCV: x right, y down, z along the axis).
    pub camera_m: [f64; 3],
    /// In the capture (column, row; continuous px).
    pub capture_px: [f64; 2],
}

fn capture_error(what: &'static str, why: String) -> LabError {
    LabError::Capture { what, why }
}

/// Checks a capture's sizes and its mask against its edge.
fn check(capture: &Capture<'_>, cfg: &CaptureConfig) -> Result<(), LabError> {
    let k = capture.intrinsics;
    k.check()?;
    let n = k.pixels();
    if capture.depth_m.len() != n {
        return Err(capture_error(
            "the depth image",
            format!(
                "it has {} values, the intrinsics say {} x {} = {n}: give the intrinsics of this image",
                capture.depth_m.len(),
                k.width_px,
                k.height_px
            ),
        ));
    }
    if capture.mask.len() != n {
        return Err(capture_error(
            "the mask",
            format!(
                "it has {} pixels, the depth image {} x {} = {n}: the mask must be the depth image's size",
                capture.mask.len(),
                k.width_px,
                k.height_px
            ),
        ));
    }
    let (w, h) = (k.width_px as usize, k.height_px as usize);
    let m = cfg.edge_margin_px as usize;
    let mut cloth = 0usize;
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if !capture.mask[i] {
                continue;
            }
            if u < m || v < m || u + m >= w || v + m >= h {
                return Err(capture_error(
                    "the capture",
                    format!(
                        "the cloth reaches the image's edge at pixel ({u}, {v}): it is cut by the edge; move \
                         the camera or the cloth so that all of it is in view"
                    ),
                ));
            }
            if reading(capture.depth_m[i]).is_some() {
                cloth += 1;
            }
        }
    }
    if cloth < cfg.min_cloth_px {
        return Err(capture_error(
            "the capture",
            format!(
                "the mask has {cloth} cloth pixels with a depth reading (at least {} are needed): there is no \
                 cloth in it; check that the mask's cloth pixels are non-zero and match the depth image",
                cfg.min_cloth_px
            ),
        ));
    }
    Ok(())
}

/// A depth value as a reading, or `None` for no reading.
fn reading(d: f32) -> Option<f64> {
    (d.is_finite() && d > 0.0).then_some(d as f64)
}

/// The camera-frame point of pixel `i` of a capture, if it has a reading.
fn point_of(k: &Intrinsics, i: usize, d: f32) -> Option<Vector3<f64>> {
    let w = k.width_px as usize;
    reading(d).map(|d| k.camera_from_pixel(Vector2::new((i % w) as f64, (i / w) as f64), d))
}

/// Fits the table's plane to the capture's pixels outside the cloth.
pub fn fit_table(capture: &Capture<'_>, cfg: &CaptureConfig) -> Result<TablePlane, LabError> {
    check(capture, cfg)?;
    fit_checked(capture, cfg)
}

/// `fit_table` on a capture `check` has passed.
fn fit_checked(capture: &Capture<'_>, cfg: &CaptureConfig) -> Result<TablePlane, LabError> {
    let k = capture.intrinsics;
    let table: Vec<Vector3<f64>> =
        (0..k.pixels()).filter(|&i| !capture.mask[i]).filter_map(|i| point_of(&k, i, capture.depth_m[i])).collect();
    let no_plane = |why: String| {
        capture_error(
            "the table plane",
            format!(
                "{why}; the table must fill much of the image around the cloth, or give the plane in a calibration file"
            ),
        )
    };
    if table.len() < 100 {
        return Err(no_plane(format!("only {} pixels outside the cloth have a depth reading", table.len())));
    }
    let stride = (table.len() / cfg.ransac_points.max(1)).max(1);
    let scored: Vec<Vector3<f64>> = table.iter().step_by(stride).copied().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut best: Option<(usize, Vector3<f64>, f64)> = None;
    for _ in 0..cfg.ransac_iterations.max(1) {
        let [a, b, c] = [0; 3].map(|_| table[rng.random_range(0..table.len())]);
        let n = (b - a).cross(&(c - a));
        if n.norm() < 1e-9 {
            continue;
        }
        let n = n.normalize();
        let d = -n.dot(&a);
        let count = scored.iter().filter(|p| (n.dot(p) + d).abs() < cfg.ransac_inlier_m).count();
        if best.is_none_or(|(c, _, _)| count > c) {
            best = Some((count, n, d));
        }
    }
    let Some((count, n, d)) = best else {
        return Err(no_plane("every sample of three table points was degenerate".into()));
    };
    if (count as f64) < 0.3 * scored.len() as f64 {
        return Err(no_plane(format!(
            "the best plane holds only {:.0} % of the pixels outside the cloth",
            100.0 * count as f64 / scored.len() as f64
        )));
    }
    // Least squares on every inlier: the normal is the smallest principal axis.
    let inliers: Vec<Vector3<f64>> =
        table.iter().filter(|p| (n.dot(p) + d).abs() < cfg.ransac_inlier_m).copied().collect();
    let mean = inliers.iter().sum::<Vector3<f64>>() / inliers.len() as f64;
    let cov = inliers.iter().fold(Matrix3::zeros(), |acc, p| {
        let q = p - mean;
        acc + q * q.transpose()
    });
    let eig = cov.symmetric_eigen();
    let (k_min, _) =
        eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |b, (i, &v)| if v < b.1 { (i, v) } else { b });
    let normal: Vector3<f64> = eig.eigenvectors.column(k_min).into();
    TablePlane::new(normal.into(), -normal.dot(&mean))
}

/// The table frame of a capture (module docs, step 2): z up from the
/// table, x along the image's x axis laid on the table, the origin under
/// the centroid of the cloth's area on the table.
pub fn table_frame(capture: &Capture<'_>, plane: &TablePlane, cfg: &CaptureConfig) -> Result<Isometry3<f64>, LabError> {
    check(capture, cfg)?;
    frame_checked(capture, plane)
}

/// `table_frame` of a capture `check` has passed.
fn frame_checked(capture: &Capture<'_>, plane: &TablePlane) -> Result<Isometry3<f64>, LabError> {
    let up = Vector3::from(plane.normal);
    let x0 = Vector3::x() - up * up.x;
    if x0.norm() < 1e-3 {
        return Err(capture_error(
            "the table plane",
            "the camera's x axis is perpendicular to the table: point the camera at the table".into(),
        ));
    }
    let x = x0.normalize();
    let y = up.cross(&x);
    let rot = Rotation3::from_basis_unchecked(&[x, y, up]);
    // Provisional origin: the foot of the camera on the plane.
    let foot = -up * plane.height_m;
    let provisional = Isometry3::from_parts(Translation3::from(foot), UnitQuaternion::from_rotation_matrix(&rot));
    let table_from_camera = provisional.inverse();
    // The cloth's area on the table, on a grid of 2 mm cells: its centroid
    // does not depend on how densely the camera samples each part.
    const CELL_M: f64 = 0.002;
    let k = capture.intrinsics;
    let mut cells = std::collections::BTreeSet::new();
    for i in (0..k.pixels()).filter(|&i| capture.mask[i]) {
        if let Some(p) = point_of(&k, i, capture.depth_m[i]) {
            let q = table_from_camera * Point3::from(p);
            cells.insert(((q.x / CELL_M).floor() as i64, (q.y / CELL_M).floor() as i64));
        }
    }
    let count = cells.len().max(1) as f64;
    let (sx, sy) = cells.iter().fold((0.0, 0.0), |(sx, sy), &(a, b)| (sx + a as f64 + 0.5, sy + b as f64 + 0.5));
    let centre = Vector3::new(sx / count * CELL_M, sy / count * CELL_M, 0.0);
    Ok(provisional * Isometry3::translation(centre.x, centre.y, 0.0))
}

/// The capture in the network's view: `table_frame`'s frame of `plane`,
/// or of the plane `fit_table` finds.
pub fn rectify(
    capture: &Capture<'_>,
    plane: Option<TablePlane>,
    camera: Camera,
    cfg: &CaptureConfig,
) -> Result<Rectified, LabError> {
    check(capture, cfg)?;
    let plane = match plane {
        Some(p) => p,
        None => fit_checked(capture, cfg)?,
    };
    let frame = frame_checked(capture, &plane)?;
    rectify_checked(capture, &frame, camera, cfg)
}

/// The capture in the network's view over a given table frame (a robot
/// loop keeps the first step's, as the simulator's camera stays put).
pub fn rectify_in(
    capture: &Capture<'_>,
    camera_from_table: &Isometry3<f64>,
    camera: Camera,
    cfg: &CaptureConfig,
) -> Result<Rectified, LabError> {
    check(capture, cfg)?;
    rectify_checked(capture, camera_from_table, camera, cfg)
}

/// `rectify_in` on a capture `check` has passed (each public entry checks once).
fn rectify_checked(
    capture: &Capture<'_>,
    camera_from_table: &Isometry3<f64>,
    camera: Camera,
    cfg: &CaptureConfig,
) -> Result<Rectified, LabError> {
    let k = capture.intrinsics;
    let table_from_camera = camera_from_table.inverse();
    let up_cam = camera_from_table.rotation * Vector3::z();
    let origin = camera_from_table.translation.vector;
    let plane = TablePlane::new(up_cam.into(), -up_cam.dot(&origin))?;
    let view = View::of(&camera);
    let (w, height) = (view.w, view.height);
    let mut sum = vec![0.0f64; w * w];
    let mut count = vec![0u32; w * w];
    let mut cloth_points = 0usize;
    let mut outside = 0usize;
    for i in (0..k.pixels()).filter(|&i| capture.mask[i]) {
        let Some(p) = point_of(&k, i, capture.depth_m[i]) else { continue };
        let q = table_from_camera * Point3::from(p);
        let depth = height - q.z;
        if depth < 0.05 {
            continue;
        }
        cloth_points += 1;
        let Some(j) = view.pixel(&q) else {
            outside += 1;
            continue;
        };
        sum[j] += q.z;
        count[j] += 1;
    }
    if outside > 0 {
        let half_m = height * view.c / view.f;
        return Err(capture_error(
            "the capture",
            format!(
                "{outside} cloth points fall outside the network's view ({:.2} m across at the table): the cloth \
                 is larger than the simulator's camera sees; fold a smaller cloth or check the mask",
                2.0 * half_m
            ),
        ));
    }
    let mut heights: Vec<Option<f64>> = (0..w * w).map(|j| (count[j] > 0).then(|| sum[j] / count[j] as f64)).collect();
    let mut filled_px = 0;
    for _ in 0..cfg.fill_passes {
        let filled = fill_holes(&heights, w);
        if filled.is_empty() {
            break;
        }
        filled_px += filled.len();
        for (j, h) in filled {
            heights[j] = Some(h);
        }
    }
    for _ in 0..cfg.smooth_passes {
        heights = smooth(&heights, w);
    }
    let depth_m = heights.iter().map(|h| h.map_or(height, |h| height - h.max(0.0)) as f32).collect();
    let mask = heights.iter().map(Option::is_some).collect();
    Ok(Rectified {
        camera,
        depth_m,
        mask,
        plane,
        camera_from_table: *camera_from_table,
        intrinsics: k,
        cloth_points,
        filled_px,
    })
}

/// The network's virtual camera over the table frame: the one projection
/// of table points into its pixels, and its inverse.
#[derive(Debug, Clone, Copy)]
struct View {
    f: f64,
    c: f64,
    height: f64,
    w: usize,
}

impl View {
    fn of(camera: &Camera) -> Self {
        Self {
            f: camera.focal_px() as f64,
            c: camera.center_px() as f64,
            height: camera.height_m as f64,
            w: camera.width_px as usize,
        }
    }

    /// The index of the pixel table point `q` (m) falls in; `None` outside the image or not below the camera.
    fn pixel(&self, q: &Point3<f64>) -> Option<usize> {
        let depth = self.height - q.z;
        let (u, v) = ((self.c + self.f * q.x / depth + 0.5).floor(), (self.c + self.f * q.y / depth + 0.5).floor());
        let w = self.w as f64;
        (depth > 0.0 && u >= 0.0 && v >= 0.0 && u < w && v < w).then(|| v as usize * self.w + u as usize)
    }

    /// The table point seen at continuous pixel `(u, v)` at `depth` (m) below the camera.
    fn table_point(&self, u: f64, v: f64, depth: f64) -> Vector3<f64> {
        Vector3::new((u - self.c) * depth / self.f, (v - self.c) * depth / self.f, self.height - depth)
    }
}

/// The 8 neighbours of pixel `j` of a `w`-square image that are inside it.
fn neighbours(j: usize, w: usize) -> impl Iterator<Item = usize> {
    let (u, v) = ((j % w) as i64, (j / w) as i64);
    (-1i64..=1)
        .flat_map(move |dv| (-1i64..=1).map(move |du| (u + du, v + dv)))
        .filter(move |&(a, b)| a >= 0 && b >= 0 && a < w as i64 && b < w as i64 && (a, b) != (u, v))
        .map(move |(a, b)| b as usize * w + a as usize)
}

/// Holes with at least 5 of their 8 neighbours on the cloth, and the mean of those.
fn fill_holes(heights: &[Option<f64>], w: usize) -> Vec<(usize, f64)> {
    (0..w * w)
        .filter(|&j| heights[j].is_none())
        .filter_map(|j| {
            let near: Vec<f64> = neighbours(j, w).filter_map(|n| heights[n]).collect();
            (near.len() >= 5).then(|| (j, near.iter().sum::<f64>() / near.len() as f64))
        })
        .collect()
}

/// A 3 x 3 mean over the cloth's pixels (the table is left out of it).
fn smooth(heights: &[Option<f64>], w: usize) -> Vec<Option<f64>> {
    (0..w * w)
        .map(|j| {
            heights[j].map(|h| {
                let (s, n) = neighbours(j, w).filter_map(|n| heights[n]).fold((h, 1.0), |(s, n), x| (s + x, n + 1.0));
                s / n
            })
        })
        .collect()
}

impl Rectified {
    /// A map of the network's view (`camera.width_px` square: a heatmap)
    /// seen from the capture: each capture pixel takes the value of the
    /// view pixel its point falls in (its reading's point; without a
    /// reading, where its ray meets the table). `None` outside the view.
    pub fn to_capture(&self, map: &[f32], depth_m: &[f32]) -> Vec<Option<f32>> {
        let k = self.intrinsics;
        let w = self.camera.width_px as usize;
        if map.len() != w * w || depth_m.len() != k.pixels() {
            return vec![None; k.pixels()];
        }
        let view = View::of(&self.camera);
        let table_from_camera = self.camera_from_table.inverse();
        let up = Vector3::from(self.plane.normal);
        (0..k.pixels())
            .map(|i| {
                let uv = Vector2::new((i % k.width_px as usize) as f64, (i / k.width_px as usize) as f64);
                let p = match reading(depth_m[i]) {
                    Some(d) => k.camera_from_pixel(uv, d),
                    None => {
                        // The ray through the pixel meets the table where up . (t r) + h = 0.
                        let r = k.camera_from_pixel(uv, 1.0);
                        let t = -self.plane.height_m / up.dot(&r);
                        if !(t.is_finite() && t > 0.0) {
                            return None;
                        }
                        r * t
                    }
                };
                view.pixel(&(table_from_camera * Point3::from(p))).map(|j| map[j])
            })
            .collect()
    }

    /// Where pixel `view_px` of the network's view is: on the cloth's
    /// surface where the view shows cloth, on the table elsewhere.
    pub fn point(&self, view_px: [f32; 2]) -> CapturePoint {
        let view = View::of(&self.camera);
        let w = view.w;
        let (u, v) = (view_px[0] as f64, view_px[1] as f64);
        let (iu, iv) = ((u + 0.5).floor(), (v + 0.5).floor());
        let depth = if iu >= 0.0 && iv >= 0.0 && (iu as usize) < w && (iv as usize) < w {
            self.depth_m[iv as usize * w + iu as usize] as f64
        } else {
            view.height
        };
        let table = view.table_point(u, v, depth);
        let cam = self.camera_from_table * Point3::from(table);
        let px = self.intrinsics.pixel_from_camera(cam.coords).unwrap_or_else(|| Vector2::new(f64::NAN, f64::NAN));
        CapturePoint { view_px, table_m: table.into(), camera_m: cam.coords.into(), capture_px: [px.x, px.y] }
    }
}

/// A learned policy acting on real captures: the network, its
/// demonstration (whose encoding it keeps between calls), the network's
/// camera and the preprocessing's settings.
#[derive(Debug, Clone)]
pub struct CapturePolicy {
    /// The policy.
    pub policy: crate::policies::Learned,
    /// The general demonstration that prompts it.
    pub demo: crate::Demonstration,
    /// The network's camera (the simulator's).
    pub camera: Camera,
    /// The preprocessing.
    pub config: CaptureConfig,
}

/// What the policy chose on a capture, for a robot (`act --json`, `serve`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureAnswer {
    /// The task.
    pub task: String,
    /// The step (1-based) of the task's `steps`.
    pub step: usize,
    /// The task's number of steps.
    pub steps: usize,
    /// The pick pixel in the capture (column, row; continuous px).
    pub pick_px: [f64; 2],
    /// The place pixel in the capture.
    pub place_px: [f64; 2],
    /// The network's confidence in the pick: the pick heatmap's peak probability.
    pub pick_confidence: f32,
    /// The place heatmap's peak probability.
    pub place_confidence: f32,
    /// Where to grasp: on the cloth's surface.
    pub pick: CapturePoint,
    /// Where to put it down: on the table or the cloth's surface.
    pub place: CapturePoint,
    /// The pick in the robot's base frame (m), where a calibration gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pick_base_m: Option<[f64; 3]>,
    /// The place in the robot's base frame (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub place_base_m: Option<[f64; 3]>,
    /// The table plane used.
    pub table_plane: TablePlane,
    /// The table frame used: capture-camera points from table points, 4 x 4 row-major (m).
    pub camera_from_table: [[f64; 4]; 4],
    /// Cloth pixels of the capture reprojected.
    pub cloth_points: usize,
    /// Pixels of the view filled from their neighbours.
    pub filled_px: usize,
    /// Time of the preprocessing (ms).
    pub preprocess_ms: f64,
    /// Time of the policy (ms).
    pub policy_ms: f64,
    /// Time of the whole decision (ms).
    pub total_ms: f64,
}

/// A transform as 4 x 4 rows.
pub fn rows_of(t: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = t.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

/// A rigid transform from 4 x 4 rows (a calibration's `base_from_camera`),
/// checked: finite, a rotation block that is a rotation (orthonormal within
/// 1e-3, determinant +1), the last row 0 0 0 1.
pub fn isometry_of(rows: &[[f64; 4]; 4]) -> Result<Isometry3<f64>, LabError> {
    let bad = |why: &str| {
        capture_error(
            "the base frame",
            format!("base_from_camera {rows:?}: {why}; give the 4 x 4 rigid transform, row-major, in metres"),
        )
    };
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return Err(bad("a value is not finite"));
    }
    if rows[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(bad("its last row is not 0 0 0 1"));
    }
    let r = Matrix3::from_fn(|i, j| rows[i][j]);
    if (r.transpose() * r - Matrix3::identity()).abs().max() > 1e-3 || r.determinant() < 0.0 {
        return Err(bad("its rotation block is not a rotation (orthonormal, determinant +1)"));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(Translation3::new(rows[0][3], rows[1][3], rows[2][3]), rot))
}

impl CapturePolicy {
    /// `policy` prompted by `demo`, through the simulator's camera and the
    /// default preprocessing.
    pub fn new(policy: crate::policies::Learned, demo: crate::Demonstration) -> Self {
        Self { policy, demo, camera: crate::Setup::default().camera, config: CaptureConfig::default() }
    }

    /// The decision at `step` (1-based) on `capture`: its table plane is
    /// `plane` or fitted; its table frame `frame` (a robot loop's first
    /// step's) or centred on the cloth. Also the view and the decision's
    /// heatmaps, for archives.
    pub fn act(
        &mut self,
        capture: &Capture<'_>,
        step: usize,
        plane: Option<TablePlane>,
        frame: Option<&Isometry3<f64>>,
        base_from_camera: Option<&Isometry3<f64>>,
    ) -> Result<(CaptureAnswer, Rectified, crate::Decision), LabError> {
        let steps = self.demo.task.steps();
        if step == 0 || step > steps {
            return Err(capture_error(
                "the step",
                format!("step {step}: {} has steps 1 to {steps} (steps count from 1)", self.demo.task),
            ));
        }
        let started = web_time::Instant::now();
        let view = match frame {
            Some(f) => rectify_in(capture, f, self.camera, &self.config)?,
            None => rectify(capture, plane, self.camera, &self.config)?,
        };
        let preprocess_ms = started.elapsed().as_secs_f64() * 1000.0;
        let obs = crate::Observation { depth_m: &view.depth_m, mask: &view.mask, width_px: view.camera.width_px };
        let decision = self.policy.decide(step - 1, &obs, &self.demo)?;
        let (pick, place) = (view.point(decision.pick_px), view.point(decision.place_px));
        for (what, p) in [("pick", &pick), ("place", &place)] {
            if !p.capture_px.iter().all(|v| v.is_finite()) {
                return Err(capture_error(
                    "the capture",
                    format!("the {what} lies behind the capture's camera: check the table plane and the intrinsics"),
                ));
            }
        }
        let in_base = |p: &CapturePoint| base_from_camera.map(|b| (b * Point3::from(p.camera_m)).coords.into());
        let peak = |map: &Option<Vec<f32>>| map.as_ref().map_or(0.0, |m| m.iter().copied().fold(0.0, f32::max));
        let answer = CaptureAnswer {
            task: self.demo.task.name().to_string(),
            step,
            steps,
            pick_px: pick.capture_px,
            place_px: place.capture_px,
            pick_confidence: peak(&decision.diagnostics.pick_heatmap),
            place_confidence: peak(&decision.diagnostics.place_heatmap),
            pick_base_m: in_base(&pick),
            place_base_m: in_base(&place),
            pick,
            place,
            table_plane: view.plane,
            camera_from_table: rows_of(&view.camera_from_table),
            cloth_points: view.cloth_points,
            filled_px: view.filled_px,
            preprocess_ms,
            policy_ms: decision.diagnostics.policy_ms,
            total_ms: started.elapsed().as_secs_f64() * 1000.0,
        };
        Ok((answer, view, decision))
    }
}

/// A depth camera's imperfections, for synthetic captures (`sim capture`
/// and the tests): Gaussian noise on every reading and pixels without one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorNoise {
    /// One standard deviation of the depth noise (m) [0.002].
    pub noise_m: f64,
    /// The fraction of pixels without a reading, lost in 2 x 2 clusters as a stereo camera loses them [0.03].
    pub holes: f64,
    /// The seed of both [0].
    pub seed: u64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self { noise_m: 0.002, holes: 0.03, seed: 0 }
    }
}

impl SensorNoise {
    /// Degrades a `width_px`-wide depth image (m; 0 is no reading) in place.
    pub fn apply(&self, depth_m: &mut [f32], width_px: usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        for d in depth_m.iter_mut().filter(|d| **d > 0.0) {
            let (a, b): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random_range(0.0..1.0));
            let z = (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos();
            *d = (*d as f64 + self.noise_m * z).max(0.0) as f32;
        }
        let h = depth_m.len() / width_px.max(1);
        if width_px < 2 || h < 2 {
            return;
        }
        let clusters = (depth_m.len() as f64 * self.holes.clamp(0.0, 1.0) / 4.0).round() as usize;
        for _ in 0..clusters {
            let (u, v) = (rng.random_range(0..width_px - 1), rng.random_range(0..h - 1));
            for (du, dv) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                depth_m[(v + dv) * width_px + u + du] = 0.0;
            }
        }
    }
}

/// The documented rule for a cloth mask from a colour image aligned to the
/// depth (`act --colour`): the table's colour is the per-channel median of
/// a band along the image's edge (5 % of its smaller side wide); a pixel is
/// cloth where its colour lies more than `threshold` (0 to 441, Euclidean
/// in RGB) from it; then only the largest 4-connected region of cloth is
/// kept (specks of the table go), and the table pixels it encloses become
/// cloth (a pattern on the cloth that matches the table does not punch
/// holes). `rgb` is row-major, 3 bytes a pixel.
pub fn mask_from_colour(rgb: &[u8], width_px: u32, height_px: u32, threshold: f64) -> Result<Vec<bool>, LabError> {
    let (w, h) = (width_px as usize, height_px as usize);
    if rgb.len() != 3 * w * h || w < 8 || h < 8 {
        return Err(capture_error(
            "the colour image",
            format!("{} bytes for {w} x {h} RGB pixels: it must be the depth image's size", rgb.len()),
        ));
    }
    let band = (w.min(h) / 20).max(1);
    let mut border: [Vec<u8>; 3] = Default::default();
    for v in 0..h {
        for u in 0..w {
            if u < band || v < band || u + band >= w || v + band >= h {
                for ch in 0..3 {
                    border[ch].push(rgb[3 * (v * w + u) + ch]);
                }
            }
        }
    }
    let table: [f64; 3] = std::array::from_fn(|ch| {
        let b = &mut border[ch];
        b.sort_unstable();
        b[b.len() / 2] as f64
    });
    let far: Vec<bool> = rgb
        .chunks_exact(3)
        .map(|p| ((0..3).map(|ch| (p[ch] as f64 - table[ch]).powi(2)).sum::<f64>()).sqrt() > threshold)
        .collect();
    // The largest 4-connected region of cloth.
    let mut label = vec![0u32; w * h];
    let (mut best, mut best_size, mut next) = (0u32, 0usize, 0u32);
    let mut stack = Vec::new();
    let neighbours4 = |j: usize| {
        let (u, v) = (j % w, j / w);
        [(u > 0).then(|| j - 1), (u + 1 < w).then(|| j + 1), (v > 0).then(|| j - w), (v + 1 < h).then(|| j + w)]
    };
    for start in 0..w * h {
        if !far[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        let mut size = 0;
        label[start] = next;
        stack.push(start);
        while let Some(j) = stack.pop() {
            size += 1;
            for n in neighbours4(j).into_iter().flatten() {
                if far[n] && label[n] == 0 {
                    label[n] = next;
                    stack.push(n);
                }
            }
        }
        if size > best_size {
            (best, best_size) = (next, size);
        }
    }
    let cloth: Vec<bool> = label.iter().map(|&l| best != 0 && l == best).collect();
    // Table pixels reachable from the edge without crossing the cloth stay table; the rest are enclosed.
    let mut outside = vec![false; w * h];
    for j in (0..w * h).filter(|&j| {
        let (u, v) = (j % w, j / w);
        (u == 0 || v == 0 || u + 1 == w || v + 1 == h) && !cloth[j]
    }) {
        outside[j] = true;
        stack.push(j);
    }
    while let Some(j) = stack.pop() {
        for n in neighbours4(j).into_iter().flatten() {
            if !cloth[n] && !outside[n] {
                outside[n] = true;
                stack.push(n);
            }
        }
    }
    Ok(outside.iter().map(|o| !o).collect())
}
