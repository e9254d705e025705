//! Self-collision: a pair list found through a uniform grid over the table,
//! kept while no particle has moved more than half its skin (a Verlet list).
//!
//! Pairs of two sleeping particles are not searched: neither moves, so they
//! cannot start to collide until one of them wakes, and `add_woken` then
//! searches the woken particle's neighbourhood at once. A cloth at rest
//! therefore costs nothing here, and a fold costs in proportion to the part
//! that moves.

use nalgebra::{Vector2, Vector3};

/// Grid cells per reach (contact distance + skin): smaller cells than the
/// reach cut the candidates scanned by about a third.
const CELLS_PER_REACH: u32 = 2;

/// Candidate particle pairs for self-collision and the grid that finds them.
#[derive(Debug, Clone, Default)]
pub struct PairList {
    /// Pairs `(i, j)` closer than contact distance + skin when found, with
    /// at least one of the two awake then.
    pub pairs: Vec<(u32, u32)>,
    built_at: Vec<Vector3<f32>>,
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    fill: Vec<u32>,
    /// Particle ids, positions, rest positions and sleep flags in cell order.
    sorted: Vec<u32>,
    sorted_pos: Vec<Vector3<f32>>,
    sorted_rest: Vec<Vector2<f32>>,
    sorted_asleep: Vec<bool>,
    awake_cells_before: Vec<u32>,
    /// Particles woken since the build and where they woke.
    woken_at: Vec<(u32, Vector3<f32>)>,
    woken_cells: isize,
    lo: Vector2<f32>,
    cell_m: f32,
    gx: usize,
    gy: usize,
    reach2: f32,
    rest2: f32,
    /// How many times the list was rebuilt (for benchmarks).
    pub rebuilds: u64,
    /// Candidate pairs examined by the rebuilds (for benchmarks).
    pub candidates: u64,
}

impl PairList {
    /// Whether a pair missing from the list may have come closer than the
    /// contact distance since the build.
    ///
    /// A pair is missing when it was at least `contact + skin` apart at the
    /// build, so it can only collide once its two particles' displacements
    /// differ by more than the skin. The displacements all lie in their
    /// bounding box, so no two differ by more than its diagonal: the list is
    /// stale when the diagonal exceeds the skin. A lifted flap that moves as
    /// one over a resting cloth thus rebuilds every skin of travel, not every
    /// half skin as the plain Verlet rule (largest displacement over half the
    /// skin) would. Pairs that `add_woken` found from a woken particle's
    /// position instead are kept while each such particle stays within half
    /// the skin of where it woke.
    pub fn is_stale(&self, positions: &[Vector3<f32>], skin_m: f32) -> bool {
        if self.built_at.len() != positions.len() {
            return true;
        }
        // Four independent running bounds, so that the minima and maxima
        // do not wait on each other.
        let (mut lo, mut hi) = ([[f32::INFINITY; 3]; 4], [[f32::NEG_INFINITY; 3]; 4]);
        let (p4, q4) = (positions.chunks_exact(4), self.built_at.chunks_exact(4));
        let tail = p4.remainder().iter().zip(q4.remainder());
        for (ps, qs) in p4.zip(q4) {
            for lane in 0..4 {
                let d = ps[lane] - qs[lane];
                for c in 0..3 {
                    lo[lane][c] = lo[lane][c].min(d[c]);
                    hi[lane][c] = hi[lane][c].max(d[c]);
                }
            }
        }
        for (p, q) in tail {
            let d = p - q;
            for c in 0..3 {
                lo[0][c] = lo[0][c].min(d[c]);
                hi[0][c] = hi[0][c].max(d[c]);
            }
        }
        let mut diag2 = 0.0;
        for c in 0..3 {
            let l = lo.iter().map(|v| v[c]).fold(f32::INFINITY, f32::min);
            let h = hi.iter().map(|v| v[c]).fold(f32::NEG_INFINITY, f32::max);
            diag2 += (h - l) * (h - l);
        }
        if diag2 > skin_m * skin_m {
            return true;
        }
        let half2 = (skin_m / 2.0) * (skin_m / 2.0);
        self.woken_at.iter().any(|&(i, w)| (positions[i as usize] - w).norm_squared() > half2)
    }

    /// Finds every pair closer than `contact_m + skin_m` of which at least
    /// one particle is awake, leaving out pairs closer than `rest_filter_m`
    /// in the rest pose (neighbours at rest).
    pub fn rebuild(
        &mut self,
        positions: &[Vector3<f32>],
        rest_xy: &[Vector2<f32>],
        asleep: &[bool],
        contact_m: f32,
        skin_m: f32,
        rest_filter_m: f32,
    ) {
        self.rebuilds += 1;
        self.woken_at.clear();
        self.built_at.clear();
        self.built_at.extend_from_slice(positions);
        self.pairs.clear();
        let n = positions.len();
        if n == 0 {
            return;
        }
        let reach = contact_m + skin_m;
        self.reach2 = reach * reach;
        self.rest2 = rest_filter_m * rest_filter_m;
        self.cell_m = reach / CELLS_PER_REACH as f32;
        self.woken_cells = ((reach + skin_m / 2.0) / self.cell_m).ceil() as isize;
        let (mut lo, mut hi) = (positions[0].xy(), positions[0].xy());
        for p in positions {
            lo = lo.inf(&p.xy());
            hi = hi.sup(&p.xy());
        }
        self.lo = lo;
        self.gx = (((hi.x - lo.x) / self.cell_m) as usize + 1).min(4096);
        self.gy = (((hi.y - lo.y) / self.cell_m) as usize + 1).min(4096);
        let (gx, gy) = (self.gx, self.gy);
        // Counting sort of the particles by cell.
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(gx * gy + 1, 0);
        for p in positions {
            let c = self.cell(p) as u32;
            self.cell_of.push(c);
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..gx * gy {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[self.fill[c as usize] as usize] = i as u32;
            self.fill[c as usize] += 1;
        }
        self.sorted_pos.clear();
        self.sorted_pos.extend(self.sorted.iter().map(|&i| positions[i as usize]));
        self.sorted_rest.clear();
        self.sorted_rest.extend(self.sorted.iter().map(|&i| rest_xy[i as usize]));
        self.sorted_asleep.clear();
        self.sorted_asleep.extend(self.sorted.iter().map(|&i| asleep[i as usize]));
        // Cells with an awake particle, counted cumulatively: a span of cells
        // in which all sleep needs no scan against another such span.
        self.awake_cells_before.clear();
        self.awake_cells_before.push(0);
        for c in 0..gx * gy {
            let span = &self.sorted_asleep[self.cell_start[c] as usize..self.cell_start[c + 1] as usize];
            let awake = !span.iter().all(|&a| a);
            let before = self.awake_cells_before[c];
            self.awake_cells_before.push(before + awake as u32);
        }
        let (reach2, rest2) = (self.reach2, self.rest2);
        let (pos, rest, ids, sleeping) = (&self.sorted_pos, &self.sorted_rest, &self.sorted, &self.sorted_asleep);
        let pairs = &mut self.pairs;
        let mut candidates = 0u64;
        let mut scan = |a: std::ops::Range<usize>, b: std::ops::Range<usize>, same: bool| {
            candidates +=
                if same { (a.len() * a.len().saturating_sub(1) / 2) as u64 } else { (a.len() * b.len()) as u64 };
            for k in a {
                let (pk, rk, sk) = (pos[k], rest[k], sleeping[k]);
                let from = if same { k + 1 } else { b.start };
                let span = pos[from..b.end].iter().zip(&rest[from..b.end]).zip(&sleeping[from..b.end]);
                for (m, ((p, r), &sm)) in span.enumerate() {
                    let near = (p - pk).norm_squared() < reach2;
                    let apart_at_rest = (r - rk).norm_squared() >= rest2;
                    if near & apart_at_rest & !(sk & sm) {
                        pairs.push((ids[k], ids[from + m]));
                    }
                }
            }
        };

        // Half stencil: each pair of cells is visited once. Cells of a row
        // are contiguous in cell order, so each stencil row is one span.
        let k = CELLS_PER_REACH as usize;
        let (cs, awake_before) = (&self.cell_start, &self.awake_cells_before);
        let all_asleep = |a: usize, b: usize| awake_before[b] == awake_before[a];
        for cy in 0..gy {
            for cx in 0..gx {
                let c = cy * gx + cx;
                let own = cs[c] as usize..cs[c + 1] as usize;
                if own.is_empty() {
                    continue;
                }
                let own_asleep = all_asleep(c, c + 1);
                if !own_asleep {
                    scan(own.clone(), own.clone(), true);
                }
                let right = (cx + k).min(gx - 1);
                if right > cx && !(own_asleep && all_asleep(c + 1, c + right - cx + 1)) {
                    scan(own.clone(), cs[c + 1] as usize..cs[c + right - cx + 1] as usize, false);
                }
                let (left, right) = (cx.saturating_sub(k), (cx + k).min(gx - 1));
                for ny in cy + 1..(cy + k + 1).min(gy) {
                    let (a, b) = (ny * gx + left, ny * gx + right + 1);
                    if !(own_asleep && all_asleep(a, b)) {
                        scan(own.clone(), cs[a] as usize..cs[b] as usize, false);
                    }
                }
            }
        }
        self.candidates += candidates;
    }

    /// Adds the pairs of particles just woken with particles still asleep
    /// (their pairs with awake particles are in the list already: found from
    /// the awake side at the build, or when that one woke).
    pub fn add_woken(&mut self, woken: &[u32], positions: &[Vector3<f32>], rest_xy: &[Vector2<f32>], asleep: &[bool]) {
        if self.built_at.len() != positions.len() {
            return; // no list yet: the next build finds everything
        }
        // A particle that fell asleep after the build may have moved up to
        // half the skin from where the grid has it: search that much farther.
        let out = self.woken_cells;
        // Two particles woken together were both asleep: their pair is added
        // once, from the lower index.
        let mut batch = woken.to_vec();
        batch.sort_unstable();
        for &i in woken {
            let (pi, ri) = (positions[i as usize], rest_xy[i as usize]);
            self.woken_at.push((i, pi));
            let c = self.cell(&pi);
            let (cx, cy) = ((c % self.gx) as isize, (c / self.gx) as isize);
            for ny in (cy - out).max(0)..=(cy + out).min(self.gy as isize - 1) {
                for nx in (cx - out).max(0)..=(cx + out).min(self.gx as isize - 1) {
                    let d = ny as usize * self.gx + nx as usize;
                    for k in self.cell_start[d] as usize..self.cell_start[d + 1] as usize {
                        let j = self.sorted[k];
                        let partner = asleep[j as usize] || (j > i && batch.binary_search(&j).is_ok());
                        if j != i
                            && partner
                            && (positions[j as usize] - pi).norm_squared() < self.reach2
                            && (rest_xy[j as usize] - ri).norm_squared() >= self.rest2
                        {
                            self.pairs.push((i, j));
                        }
                    }
                }
            }
        }
    }

    fn cell(&self, p: &Vector3<f32>) -> usize {
        let cx = (((p.x - self.lo.x) / self.cell_m).max(0.0) as usize).min(self.gx - 1);
        let cy = (((p.y - self.lo.y) / self.cell_m).max(0.0) as usize).min(self.gy - 1);
        cy * self.gx + cx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_brute_force_pairs() {
        // A two-layer patch: a 6 x 6 grid and a copy 9 mm above, shifted.
        let s = 0.00625;
        let mut positions = Vec::new();
        let mut rest = Vec::new();
        for layer in 0..2 {
            for y in 0..6 {
                for x in 0..6 {
                    let p =
                        Vector3::new(x as f32 * s + layer as f32 * 0.002, y as f32 * s, 0.005 + layer as f32 * 0.009);
                    positions.push(p);
                    rest.push(Vector2::new(x as f32 * s, y as f32 * s + layer as f32 * 1.0));
                }
            }
        }
        let mut list = PairList::default();
        list.rebuild(&positions, &rest, &vec![false; positions.len()], 0.01125, 0.003, 0.01125);
        let mut got: Vec<(u32, u32)> = list.pairs.iter().map(|&(i, j)| (i.min(j), i.max(j))).collect();
        got.sort_unstable();
        let mut want = Vec::new();
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                let close = (positions[i] - positions[j]).norm() < 0.01425;
                let rest_close = (rest[i] - rest[j]).norm() < 0.01125;
                if close && !rest_close {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
        assert!(!list.is_stale(&positions, 0.003));
        // One particle moving 2 mm toward resting ones cannot close a 3 mm skin...
        positions[3].z += 0.002;
        assert!(!list.is_stale(&positions, 0.003));
        // ...nor can the whole patch moving together...
        let shifted: Vec<Vector3<f32>> = positions.iter().map(|p| p + Vector3::new(0.01, 0.0, 0.0)).collect();
        let mut moved = shifted.clone();
        moved[3].z -= 0.002;
        assert!(!list.is_stale(&moved, 0.003));
        // ...but two particles moving 1.6 mm toward each other can.
        positions[3].z -= 0.002;
        positions[5].x += 0.0016;
        positions[6].x -= 0.0016;
        assert!(list.is_stale(&positions, 0.003));
    }
}

impl PairList {
    /// Appends the whole list, build state included, in `state_bytes`' form.
    pub(crate) fn write(&self, w: &mut crate::state_bytes::Writer) {
        let flat: Vec<u32> = self.pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
        w.u32s(&flat);
        w.v3s(&self.built_at);
        w.u32s(&self.cell_of);
        w.u32s(&self.cell_start);
        w.u32s(&self.fill);
        w.u32s(&self.sorted);
        w.v3s(&self.sorted_pos);
        w.v2s(&self.sorted_rest);
        w.bools(&self.sorted_asleep);
        w.u32s(&self.awake_cells_before);
        let ids: Vec<u32> = self.woken_at.iter().map(|w| w.0).collect();
        let at: Vec<Vector3<f32>> = self.woken_at.iter().map(|w| w.1).collect();
        w.u32s(&ids);
        w.v3s(&at);
        w.u64(self.woken_cells as u64);
        w.v2s(&[self.lo]);
        w.f32s(&[self.cell_m, self.reach2, self.rest2]);
        w.u64(self.gx as u64);
        w.u64(self.gy as u64);
        w.u64(self.rebuilds);
        w.u64(self.candidates);
    }

    /// Whether a list read back fits a cloth of `n` particles: every index
    /// in range and the build's arrays of one length (else the solver would
    /// index past them).
    pub(crate) fn check(&self, n: usize) -> Result<(), String> {
        let len_ok = |len: usize| len == 0 || len == n;
        let lens = [
            self.built_at.len(),
            self.cell_of.len(),
            self.sorted.len(),
            self.sorted_pos.len(),
            self.sorted_rest.len(),
            self.sorted_asleep.len(),
        ];
        if !lens.iter().all(|&l| len_ok(l)) || !(lens[1..].iter().all(|&l| l == lens[1])) {
            return Err(format!("pair-list arrays of lengths {lens:?} for {n} particles"));
        }
        let ids = self.pairs.iter().flat_map(|&(i, j)| [i, j]).chain(self.sorted.iter().copied());
        if ids.chain(self.woken_at.iter().map(|w| w.0)).any(|i| i as usize >= n) {
            return Err(format!("a particle index past the cloth's {n}"));
        }
        let cells = self.cell_start.len();
        if lens[1] > 0 && (cells != self.gx * self.gy + 1 || self.cell_of.iter().any(|&c| c as usize + 1 >= cells)) {
            return Err("a pair-list grid that does not fit its cells".into());
        }
        if self.cell_start.iter().any(|&s| s as usize > n) || self.cell_start.windows(2).any(|w| w[0] > w[1]) {
            return Err("pair-list cells out of order".into());
        }
        Ok(())
    }

    /// Reads back what `write` wrote.
    pub(crate) fn read(r: &mut crate::state_bytes::Reader<'_>) -> Result<Self, crate::SimError> {
        let bad = |why: &str| crate::SimError::BadSolverState { why: why.to_string() };
        let flat = r.u32s()?;
        if flat.len() % 2 != 0 {
            return Err(bad("an odd count of pair ends"));
        }
        let pairs = flat.chunks_exact(2).map(|p| (p[0], p[1])).collect();
        let built_at = r.v3s()?;
        let cell_of = r.u32s()?;
        let cell_start = r.u32s()?;
        let fill = r.u32s()?;
        let sorted = r.u32s()?;
        let sorted_pos = r.v3s()?;
        let sorted_rest = r.v2s()?;
        let sorted_asleep = r.bools()?;
        let awake_cells_before = r.u32s()?;
        let ids = r.u32s()?;
        let at = r.v3s()?;
        if ids.len() != at.len() {
            return Err(bad("woken particles without their places"));
        }
        let woken_at = ids.into_iter().zip(at).collect();
        let woken_cells = r.u64()? as isize;
        let lo = *r.v2s()?.first().ok_or_else(|| bad("no grid origin"))?;
        let [cell_m, reach2, rest2] = <[f32; 3]>::try_from(r.f32s()?).map_err(|_| bad("grid sizes"))?;
        let gx = usize::try_from(r.u64()?).map_err(|_| bad("grid width"))?;
        let gy = usize::try_from(r.u64()?).map_err(|_| bad("grid height"))?;
        let rebuilds = r.u64()?;
        let candidates = r.u64()?;
        Ok(Self {
            pairs,
            built_at,
            cell_of,
            cell_start,
            fill,
            sorted,
            sorted_pos,
            sorted_rest,
            sorted_asleep,
            awake_cells_before,
            woken_at,
            woken_cells,
            lo,
            cell_m,
            gx,
            gy,
            reach2,
            rest2,
            rebuilds,
            candidates,
        })
    }
}
