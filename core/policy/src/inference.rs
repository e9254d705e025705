//! From depth images to an action: the one preprocessing function that
//! training and inference share, and `infer`, which runs the network and
//! reads the pick and place pixels off its heatmaps (SPEC section 9).

use candle_core::{Device, Tensor};

use crate::error::{Context, PolicyError};
use crate::model::{BlockAttention, Foldsformer, GoalEncoding};
use crate::train::augment::Motion;

/// Depth preprocessing, documented once for training and inference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preprocess {
    /// Depth of the bare table (m). Default 0.65, the camera's height.
    pub table_depth_m: f32,
    /// Heights above the table are divided by this (m). Default 0.05: one
    /// layer of cloth reads 0.1, four layers about 0.8.
    pub height_scale_m: f32,
}

impl Default for Preprocess {
    fn default() -> Self {
        Self { table_depth_m: 0.65, height_scale_m: 0.05 }
    }
}

impl Preprocess {
    /// One depth image (m, `src_px` square, row-major) to the network's
    /// input: the cloth's height above the table over `height_scale_m`,
    /// clamped to [0, 1], so the table reads 0 (the background the
    /// reference code zeroes); then averaged down, or repeated up, to
    /// `dst_px` square. `src_px` must be a whole multiple or divisor of `dst_px`.
    pub fn frame(&self, depth_m: &[f32], src_px: usize, dst_px: usize) -> Result<Vec<f32>, PolicyError> {
        if depth_m.len() != src_px * src_px {
            return Err(PolicyError::Input(format!(
                "a depth frame of {} values, expected {src_px} x {src_px}",
                depth_m.len()
            )));
        }
        if let Some(bad) = depth_m.iter().find(|d| !d.is_finite()) {
            return Err(PolicyError::Input(format!("a depth value is {bad}: depth must be finite")));
        }
        let height: Vec<f32> =
            depth_m.iter().map(|d| ((self.table_depth_m - d) / self.height_scale_m).clamp(0.0, 1.0)).collect();
        if src_px == dst_px {
            return Ok(height);
        }
        if src_px.is_multiple_of(dst_px) {
            let k = src_px / dst_px;
            let mut out = vec![0.0; dst_px * dst_px];
            for v in 0..dst_px {
                for u in 0..dst_px {
                    let mut sum = 0.0;
                    for dv in 0..k {
                        for du in 0..k {
                            sum += height[(v * k + dv) * src_px + u * k + du];
                        }
                    }
                    out[v * dst_px + u] = sum / (k * k) as f32;
                }
            }
            return Ok(out);
        }
        if dst_px.is_multiple_of(src_px) {
            let k = dst_px / src_px;
            return Ok((0..dst_px * dst_px).map(|i| height[(i / dst_px / k) * src_px + (i % dst_px) / k]).collect());
        }
        Err(PolicyError::Input(format!("cannot resize {src_px} px to {dst_px} px: one must divide the other")))
    }
}

/// What the network decided.
#[derive(Debug, Clone)]
pub struct Inference {
    /// Pick pixel (column, row) in the input images, on the cloth.
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// Pick heatmap as probabilities (sigmoid of the logits), network resolution, row-major.
    pub pick_heatmap: Vec<f32>,
    /// Place heatmap as probabilities.
    pub place_heatmap: Vec<f32>,
    /// Heatmap width and height (px).
    pub heatmap_px: usize,
    /// Attention of every block, if asked for.
    pub attention: Option<Vec<BlockAttention>>,
}

/// Sub-goal encodings kept between steps (`Foldsformer::encode_goals`):
/// within an episode the demonstration does not change, so each step runs
/// only the observation's pass. Keyed by the preprocessed sub-goal frames
/// themselves, so a changed demonstration is never served a stale entry;
/// an entry of another network is refused (`forward_encoded`). Captured
/// attention keeps the sub-goals' time self-attention, not their space
/// attention (so `Inference::attention`'s `space` is the observation's).
#[derive(Debug, Clone, Default)]
pub struct GoalCache {
    entries: Vec<(Vec<f32>, GoalEncoding)>,
}

impl GoalCache {
    /// How many encodings are kept: a goal-conditioned model sees one
    /// sub-goal a step, so one entry per step of the longest task.
    pub const CAPACITY: usize = 8;

    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The encoding of `frames` (preprocessed, [1, S, n, n] row-major),
    /// computed on a miss. An entry without attention is recomputed when
    /// `capture` asks for it.
    fn get(&mut self, model: &Foldsformer, frames: Vec<f32>, capture: bool) -> Result<&GoalEncoding, PolicyError> {
        let fits = |e: &GoalEncoding| e.model == model.id() && (e.has_attention() || !capture);
        let hit = self.entries.iter().position(|(k, e)| *k == frames && fits(e));
        if let Some(k) = hit {
            // Most recently used last.
            let entry = self.entries.remove(k);
            self.entries.push(entry);
        } else {
            let n = model.config().img_px;
            let s = frames.len() / (n * n);
            let x = Tensor::from_vec(frames.clone(), (1, s, n, n), &Device::Cpu).ctx("sub-goals")?;
            let mut encoding = model.encode_goals(&x, capture)?;
            // The sub-goals' own space attention is most of a captured
            // encoding (about 100 MB for the paper preset) and no step reads it.
            encoding.drop_space_attention();
            self.entries.retain(|(k, e)| *k != frames || e.model != model.id());
            if self.entries.len() >= Self::CAPACITY {
                self.entries.remove(0);
            }
            self.entries.push((frames, encoding));
        }
        self.entries.last().map(|(_, e)| e).ok_or_else(|| PolicyError::Input("the sub-goal cache is empty".into()))
    }
}

/// Runs the network on one observation and its sub-goals (depth, m, all
/// `src_px` square) and reads off the action. The pick is the pick
/// heatmap's maximum moved to the nearest cloth pixel of `mask`; the place
/// is the place heatmap's maximum. Goal-conditioned models take one sub-goal.
pub fn infer(
    model: &Foldsformer,
    observation_m: &[f32],
    subgoals_m: &[&[f32]],
    mask: &[bool],
    src_px: usize,
    capture: bool,
) -> Result<Inference, PolicyError> {
    infer_cached(model, &mut GoalCache::new(), observation_m, subgoals_m, mask, src_px, capture)
}

/// `infer`, keeping the sub-goals' encoding in `cache` for the next call:
/// the same output, bit for bit, as encoding them afresh, and only the
/// observation's pass when the sub-goals are ones the cache has seen.
pub fn infer_cached(
    model: &Foldsformer,
    cache: &mut GoalCache,
    observation_m: &[f32],
    subgoals_m: &[&[f32]],
    mask: &[bool],
    src_px: usize,
    capture: bool,
) -> Result<Inference, PolicyError> {
    infer_views(model, cache, observation_m, subgoals_m, mask, src_px, capture, &[Motion::IDENTITY])
}

/// The views of `--views tta` (`infer_views`): the observation as it is and
/// moved by the training augmentation's kind of motion (SPEC section 8),
/// inside its range (5 degrees, 5 px at 224): turned 2 and 4 degrees each
/// way, and shifted 4 px at 224 (2 network pixels at 112) each way along
/// each axis. Nine views.
pub fn tta_views(n: usize) -> Vec<Motion> {
    let s = whole_px(4.0, n);
    let turn = Motion::turn;
    let shift = |x: f32, y: f32| Motion::shifted([x, y]);
    vec![
        Motion::IDENTITY,
        turn(-4.0),
        turn(-2.0),
        turn(2.0),
        turn(4.0),
        shift(s, 0.0),
        shift(-s, 0.0),
        shift(0.0, s),
        shift(0.0, -s),
    ]
}

/// The views of `--views wide` (`infer_views`): the observation as it is
/// and shifted 8 px at 224 (a quarter of a `cpu` patch) each way along
/// each axis and both diagonals, past training's 5 px. Nine views.
pub fn wide_views(n: usize) -> Vec<Motion> {
    let s = whole_px(8.0, n);
    let mut views = vec![Motion::IDENTITY];
    for (x, y) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)]
    {
        views.push(Motion::shifted([x * s, y * s]));
    }
    views
}

/// The views of `--views patch` (`infer_views`): the observation shifted
/// by every combination of -1, 0, 1 and 2 quarters of a patch along each
/// axis (at the `cpu` preset, 4 px of 112), so that a corner falls at each
/// quarter of its patch in one view or another. Sixteen views, the
/// identity first.
pub fn patch_views(patch_px: usize) -> Vec<Motion> {
    let q = (patch_px as f32 / 4.0).round().max(1.0);
    let mut views = vec![Motion::IDENTITY];
    for y in [0.0, -1.0, 1.0, 2.0] {
        for x in [0.0, -1.0, 1.0, 2.0] {
            if x != 0.0 || y != 0.0 {
                views.push(Motion::shifted([x * q, y * q]));
            }
        }
    }
    views
}

/// A length at 224 px as whole pixels at `n` px, at least one.
fn whole_px(px_at_224: f64, n: usize) -> f32 {
    (crate::train::augment::scaled(px_at_224, n) as f32).round().max(1.0)
}

/// `infer_cached` on each of `views` of the observation (the sub-goals
/// stay as they are): each view's heatmaps are brought back onto the
/// observation (`Motion::pull_back`) and averaged, and the action is read
/// off the mean. Test-time augmentation, ours, not the paper's: training
/// moved the observation alike, so the network should read each view the
/// same, and the mean keeps what they agree on. A view says nothing where
/// it moved a pixel out of the frame, and counts as 0 there (so the mean
/// is damped within a shift of the image's edge; docs/HISTORY.md#views
/// measures that this is not where the gain comes from). Attention, if
/// captured, is the identity view's (none without one). One view, the
/// identity, is `infer_cached` bit for bit.
#[allow(clippy::too_many_arguments)]
pub fn infer_views(
    model: &Foldsformer,
    cache: &mut GoalCache,
    observation_m: &[f32],
    subgoals_m: &[&[f32]],
    mask: &[bool],
    src_px: usize,
    capture: bool,
    views: &[Motion],
) -> Result<Inference, PolicyError> {
    let cfg = model.config();
    if subgoals_m.len() + 1 != cfg.frames {
        return Err(PolicyError::Input(format!(
            "{} sub-goal frames, the model takes {}",
            subgoals_m.len(),
            cfg.frames - 1
        )));
    }
    if mask.len() != src_px * src_px {
        return Err(PolicyError::Input(format!("a mask of {} pixels, expected {src_px} x {src_px}", mask.len())));
    }
    if views.is_empty() {
        return Err(PolicyError::Input("no views of the observation to read".into()));
    }
    let pre = Preprocess::default();
    let n = cfg.img_px;
    let obs = pre.frame(observation_m, src_px, n)?;
    let mut goals = Vec::with_capacity(subgoals_m.len() * n * n);
    for g in subgoals_m {
        goals.extend(pre.frame(g, src_px, n)?);
    }
    let probs = |t: &Tensor| -> Result<Vec<f32>, PolicyError> {
        candle_nn::ops::sigmoid(t).and_then(|p| p.flatten_all()).and_then(|p| p.to_vec1()).ctx("heatmap")
    };
    let mut pick_heatmap = vec![0.0f32; n * n];
    let mut place_heatmap = vec![0.0f32; n * n];
    let mut attention = None;
    let encoding = cache.get(model, goals, capture)?;
    for view in views {
        let x = Tensor::from_vec(view.warp(&obs, n), (1, 1, n, n), &Device::Cpu).ctx("input")?;
        // The observation's attention is the identity view's.
        let capture = capture && attention.is_none() && *view == Motion::IDENTITY;
        let out = model.forward_encoded(&x, encoding, capture)?;
        for (sum, map) in [(&mut pick_heatmap, &out.pick_logits), (&mut place_heatmap, &out.place_logits)] {
            for (s, p) in sum.iter_mut().zip(view.pull_back(&probs(map)?, n)) {
                *s += p;
            }
        }
        if capture {
            attention = out.attention;
        }
    }
    // Where a view moved a pixel out of its frame, its map reads 0 there:
    // near the edge fewer views count, and the mean is lower.
    if views.len() > 1 {
        let w = 1.0 / views.len() as f32;
        pick_heatmap.iter_mut().chain(place_heatmap.iter_mut()).for_each(|p| *p *= w);
    }
    let argmax = |h: &[f32]| h.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(k, _)| k);
    let to_src = |k: usize| network_to_src(k, n, src_px);
    let pick_raw = to_src(argmax(&pick_heatmap));
    let pick_px = nearest_cloth_pixel(mask, src_px, pick_raw).unwrap_or(pick_raw);
    Ok(Inference {
        pick_px,
        place_px: to_src(argmax(&place_heatmap)),
        pick_heatmap,
        place_heatmap,
        heatmap_px: n,
        attention,
    })
}

/// The place heatmap's maximum (`heatmap`, `n` square) over the network
/// pixels that cover cloth (any of the source pixels they stand for is in
/// `mask`, `src_px` square), at `src_px` like `Inference::place_px`; `None`
/// when none does. A decoding of ours, not the paper's (SPEC section 9 takes
/// the maximum anywhere): every task's expert places on the cloth.
pub fn place_on_cloth(heatmap: &[f32], n: usize, mask: &[bool], src_px: usize) -> Option<[f32; 2]> {
    if n == 0 || heatmap.len() != n * n || mask.len() != src_px * src_px {
        return None;
    }
    // Source pixel (x, y) belongs to network pixel (x n / src, y n / src).
    let mut covers = vec![false; n * n];
    for k in (0..mask.len()).filter(|&k| mask[k]) {
        covers[(k / src_px * n / src_px) * n + (k % src_px) * n / src_px] = true;
    }
    let best = heatmap.iter().enumerate().filter(|&(k, _)| covers[k]).max_by(|a, b| a.1.total_cmp(b.1))?.0;
    Some(network_to_src(best, n, src_px))
}

/// The heatmap's peak at `p` (a `src_px` image's pixel, as `Inference`
/// gives it) read to a fraction of a network pixel: along each axis, the
/// vertex of the parabola through the log-probabilities of `p`'s network
/// pixel and its two neighbours, which is the centre exactly when the
/// heatmap is a Gaussian blob (as the training targets are), kept within
/// half a pixel of it. At the image's edge, or where the three do not bend
/// down, that axis keeps the pixel's centre. A decoding of ours: SPEC
/// section 9 takes the pixel, which at the `cpu` preset's 112 px is 4.8 mm
/// of table, twice the paper's.
pub fn refine_peak(heatmap: &[f32], n: usize, src_px: usize, p: [f32; 2]) -> [f32; 2] {
    if n == 0 || src_px == 0 || heatmap.len() != n * n {
        return p;
    }
    let scale = src_px as f32 / n as f32;
    let cell = |c: f32| (((c + 0.5) / scale).floor().max(0.0) as usize).min(n - 1);
    let (u, v) = (cell(p[0]), cell(p[1]));
    let ln = |x: usize, y: usize| heatmap[y * n + x].max(f32::MIN_POSITIVE).ln();
    let offset = |at: usize, get: &dyn Fn(usize) -> f32| -> f32 {
        if at == 0 || at + 1 >= n {
            return 0.0;
        }
        let (a, b, c) = (get(at - 1), get(at), get(at + 1));
        let bend = a - 2.0 * b + c;
        if !(bend < 0.0) {
            return 0.0;
        }
        (0.5 * (a - c) / bend).clamp(-0.5, 0.5)
    };
    let du = offset(u, &|x| ln(x, v));
    let dv = offset(v, &|y| ln(u, y));
    [(u as f32 + 0.5 + du) * scale - 0.5, (v as f32 + 0.5 + dv) * scale - 0.5]
}

/// Network pixel `k` (of `n` x `n`, row-major) as a `src_px` image's pixel:
/// network pixel (u, v) covers source pixels around ((u + 0.5) s - 0.5).
fn network_to_src(k: usize, n: usize, src_px: usize) -> [f32; 2] {
    let scale = src_px as f32 / n as f32;
    [((k % n) as f32 + 0.5) * scale - 0.5, ((k / n) as f32 + 0.5) * scale - 0.5]
}

/// The mask pixel nearest to `p` (lowest index on ties), if any.
pub fn nearest_cloth_pixel(mask: &[bool], width_px: usize, p: [f32; 2]) -> Option<[f32; 2]> {
    mask.iter().enumerate().filter(|(_, m)| **m).map(|(k, _)| [(k % width_px) as f32, (k / width_px) as f32]).min_by(
        |a, b| {
            let da = (a[0] - p[0]).powi(2) + (a[1] - p[1]).powi(2);
            let db = (b[0] - p[0]).powi(2) + (b[1] - p[1]).powi(2);
            da.total_cmp(&db)
        },
    )
}

#[cfg(test)]
mod tests {
    use super::place_on_cloth;

    /// A Gaussian blob's centre is found to a small fraction of a pixel
    /// wherever it lies inside its pixel; at the edge the pixel stands.
    #[test]
    fn the_refined_peak_is_a_gaussian_blobs_centre() {
        let n = 16;
        let blob = |cx: f32, cy: f32| -> Vec<f32> {
            (0..n * n)
                .map(|k| {
                    let (x, y) = ((k % n) as f32 - cx, (k / n) as f32 - cy);
                    (-(x * x + y * y) / (2.0 * 1.25f32.powi(2))).exp()
                })
                .collect()
        };
        // At 32 px a network pixel u covers source pixels 2u, 2u + 1: centre 2u + 0.5.
        for (cx, cy) in [(7.0, 5.0), (7.3, 5.45), (6.6, 9.9), (10.49, 3.2)] {
            let heat = blob(cx, cy);
            let k = heat.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
            let pixel = [((k % n) as f32 + 0.5) * 2.0 - 0.5, ((k / n) as f32 + 0.5) * 2.0 - 0.5];
            let got = super::refine_peak(&heat, n, 32, pixel);
            let want = [(cx + 0.5) * 2.0 - 0.5, (cy + 0.5) * 2.0 - 0.5];
            for a in 0..2 {
                assert!((got[a] - want[a]).abs() < 1e-3, "blob at ({cx}, {cy}): {got:?}, want {want:?}");
            }
        }
        // On the image's edge that axis keeps the pixel's centre; a flat map stays put.
        let heat = blob(0.2, 7.3);
        let got = super::refine_peak(&heat, n, 32, [0.5, 14.5]);
        assert_eq!(got[0], 0.5);
        assert!((got[1] - 15.1).abs() < 1e-3, "{got:?}");
        assert_eq!(super::refine_peak(&[0.5; 256], n, 32, [8.5, 2.5]), [8.5, 2.5]);
    }

    #[test]
    fn the_place_on_cloth_is_the_best_network_pixel_over_cloth() {
        // A 4 x 4 heatmap over an 8 x 8 image whose cloth is its left half.
        let mut heat = vec![0.0f32; 16];
        heat[3] = 0.9; // network pixel (3, 0): over the bare table
        heat[4 + 1] = 0.5; // (1, 1): over cloth
        heat[8] = 0.4; // (0, 2): over cloth, lower
        let mask: Vec<bool> = (0..64).map(|k| k % 8 < 4).collect();
        // Network pixel (1, 1) stands for source pixels 2..4: centre 2.5.
        assert_eq!(place_on_cloth(&heat, 4, &mask, 8), Some([2.5, 2.5]));
        // A network pixel with one cloth pixel of its four counts.
        let mut one = vec![false; 64];
        one[7 * 8 + 7] = true;
        assert_eq!(place_on_cloth(&heat, 4, &one, 8), Some([6.5, 6.5]));
        assert_eq!(place_on_cloth(&heat, 4, &[false; 64], 8), None, "no cloth, no place");
        assert_eq!(place_on_cloth(&heat, 4, &mask[..10], 8), None, "a mask of the wrong size");
    }
}
