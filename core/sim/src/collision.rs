//! Self-collision: a pair list found through a uniform grid over the table,
//! kept while no particle has moved more than half its skin (a Verlet list).

use nalgebra::{Vector2, Vector3};

/// Candidate particle pairs for self-collision and the grid that finds them.
#[derive(Debug, Clone, Default)]
pub struct PairList {
    /// Pairs `(i, j)`, `i < j`, closer than contact distance + skin when found.
    pub pairs: Vec<(u32, u32)>,
    built_at: Vec<Vector3<f32>>,
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    fill: Vec<u32>,
    /// Positions and rest positions in cell order, for cache-friendly scans.
    sorted_pos: Vec<Vector3<f32>>,
    sorted_rest: Vec<Vector2<f32>>,
    /// How many times the list was rebuilt (for benchmarks).
    pub rebuilds: u64,
}

impl PairList {
    /// Whether some particle moved more than half the skin since the last build.
    pub fn is_stale(&self, positions: &[Vector3<f32>], skin_m: f32) -> bool {
        if self.built_at.len() != positions.len() {
            return true;
        }
        let limit = (skin_m / 2.0) * (skin_m / 2.0);
        positions.iter().zip(&self.built_at).any(|(p, q)| (p - q).norm_squared() > limit)
    }

    /// Finds every pair closer than `contact_m + skin_m`, leaving out pairs
    /// closer than `rest_filter_m` in the rest pose (neighbours at rest).
    pub fn rebuild(
        &mut self,
        positions: &[Vector3<f32>],
        rest_xy: &[Vector2<f32>],
        contact_m: f32,
        skin_m: f32,
        rest_filter_m: f32,
    ) {
        self.rebuilds += 1;
        self.built_at.clear();
        self.built_at.extend_from_slice(positions);
        self.pairs.clear();
        let n = positions.len();
        if n == 0 {
            return;
        }
        let cell = contact_m + skin_m;
        let (mut lo, mut hi) = (positions[0].xy(), positions[0].xy());
        for p in positions {
            lo = lo.inf(&p.xy());
            hi = hi.sup(&p.xy());
        }
        let gx = (((hi.x - lo.x) / cell) as usize + 1).min(4096);
        let gy = (((hi.y - lo.y) / cell) as usize + 1).min(4096);
        let cell_xy = |p: &Vector3<f32>| {
            let cx = (((p.x - lo.x) / cell) as usize).min(gx - 1);
            let cy = (((p.y - lo.y) / cell) as usize).min(gy - 1);
            (cx, cy)
        };
        // Counting sort of the particles by cell.
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(gx * gy + 1, 0);
        for p in positions {
            let (cx, cy) = cell_xy(p);
            let c = (cy * gx + cx) as u32;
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
        let reach2 = cell * cell;
        let rest2 = rest_filter_m * rest_filter_m;
        let (pos, rest, ids) = (&self.sorted_pos, &self.sorted_rest, &self.sorted);
        let pairs = &mut self.pairs;
        let mut scan = |a: std::ops::Range<usize>, b: std::ops::Range<usize>, same: bool| {
            for k in a.clone() {
                let (pk, rk) = (pos[k], rest[k]);
                let from = if same { k + 1 } else { b.start };
                for m in from..b.end {
                    if (pos[m] - pk).norm_squared() < reach2 && (rest[m] - rk).norm_squared() >= rest2 {
                        let (i, j) = (ids[k], ids[m]);
                        pairs.push((i.min(j), i.max(j)));
                    }
                }
            }
        };
        // Half stencil: each pair of cells is visited once.
        const STENCIL: [(isize, isize); 4] = [(1, 0), (-1, 1), (0, 1), (1, 1)];
        let cs = &self.cell_start;
        for cy in 0..gy {
            for cx in 0..gx {
                let c = cy * gx + cx;
                let own = cs[c] as usize..cs[c + 1] as usize;
                if own.is_empty() {
                    continue;
                }
                scan(own.clone(), own.clone(), true);
                for (dx, dy) in STENCIL {
                    let (nx, ny) = (cx as isize + dx, cy as isize + dy);
                    if nx < 0 || ny < 0 || nx >= gx as isize || ny >= gy as isize {
                        continue;
                    }
                    let d = ny as usize * gx + nx as usize;
                    scan(own.clone(), cs[d] as usize..cs[d + 1] as usize, false);
                }
            }
        }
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
        list.rebuild(&positions, &rest, 0.01125, 0.003, 0.01125);
        let mut got = list.pairs.clone();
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
        positions[3].z += 0.002;
        assert!(list.is_stale(&positions, 0.003));
    }
}
