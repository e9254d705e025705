//! The kernels of one XPBD substep and the sleeping bookkeeping they share.
//! `Sim::step_frame` (in `sim.rs`) calls them in order; each documents what
//! it reads and moves.

use nalgebra::Vector3;

use crate::cloth::Cloth;
use crate::topology::ConstraintKind;

/// A distance constraint as the solver walks it: 16 bytes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Packed {
    pub i: u32,
    pub j: u32,
    pub rest_m: f32,
    pub compliance: f32,
}

/// Which particles sleep, the effective inverse masses, and the
/// constraints worth visiting this frame.
#[derive(Debug, Clone)]
pub(crate) struct Sleep {
    pub asleep: Vec<bool>,
    pub slow_frames: Vec<u32>,
    /// Inverse mass this substep: 0 for sleeping and held particles.
    pub w: Vec<f32>,
    /// The particles that can move (w > 0), for loops that skip the rest.
    pub moving: Vec<u32>,
    pub inv_mass: Vec<f32>,
    /// Ids of the constraints visited this frame (at least one end awake).
    pub active: Vec<u32>,
    /// The same constraints, copied in that order for the solver to stream.
    pub active_c: Vec<Packed>,
    /// Every constraint, by id.
    pub packed: Vec<Packed>,
    pub is_active: Vec<bool>,
    /// Each constraint's error when one of its particles last fell asleep (m).
    pub sleep_err: Vec<f32>,
    /// Constraint ids touching each particle (CSR: `adj_start[i]..adj_start[i + 1]`).
    pub adj_start: Vec<u32>,
    pub adj: Vec<u32>,
    /// Particles woken since the pair list last heard of it.
    pub woken: Vec<u32>,
}

impl Sleep {
    pub fn new(inv_mass: &[f32], packed: Vec<Packed>) -> Self {
        let n = inv_mass.len();
        let mut adj_start = vec![0u32; n + 1];
        for c in &packed {
            adj_start[c.i as usize + 1] += 1;
            adj_start[c.j as usize + 1] += 1;
        }
        for i in 0..n {
            adj_start[i + 1] += adj_start[i];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![0u32; 2 * packed.len()];
        for (k, c) in packed.iter().enumerate() {
            for p in [c.i as usize, c.j as usize] {
                adj[fill[p] as usize] = k as u32;
                fill[p] += 1;
            }
        }
        Self {
            asleep: vec![false; n],
            slow_frames: vec![0; n],
            w: inv_mass.to_vec(),
            moving: Vec::with_capacity(n),
            inv_mass: inv_mass.to_vec(),
            active: Vec::with_capacity(packed.len()),
            active_c: Vec::with_capacity(packed.len()),
            is_active: vec![false; packed.len()],
            sleep_err: vec![0.0; packed.len()],
            packed,
            adj_start,
            adj,
            woken: Vec::new(),
        }
    }

    pub fn wake_all(&mut self) {
        self.asleep.iter_mut().for_each(|a| *a = false);
        self.slow_frames.iter_mut().for_each(|s| *s = 0);
    }

    /// Effective masses and the active constraint list for a new frame.
    pub fn begin_frame(&mut self, held: Option<usize>) {
        if let Some(g) = held {
            if self.asleep[g] {
                self.woken.push(g as u32);
            }
            self.asleep[g] = false;
            self.slow_frames[g] = 0;
        }
        for (w, (&a, &m)) in self.w.iter_mut().zip(self.asleep.iter().zip(&self.inv_mass)) {
            *w = if a { 0.0 } else { m };
        }
        if let Some(g) = held {
            self.w[g] = 0.0;
        }
        self.moving.clear();
        self.moving.extend((0..self.w.len() as u32).filter(|&i| self.w[i as usize] != 0.0));
        self.active.clear();
        self.active_c.clear();
        for (k, c) in self.packed.iter().enumerate() {
            let on = !(self.asleep[c.i as usize] && self.asleep[c.j as usize]);
            self.is_active[k] = on;
            if on {
                self.active.push(k as u32);
                self.active_c.push(*c);
            }
        }
    }

    /// Wakes particle `i`, brings its constraints in; returns its inverse mass.
    pub fn wake(&mut self, i: usize, x: &[Vector3<f32>], prev: &mut [Vector3<f32>], v: &mut [Vector3<f32>]) -> f32 {
        self.asleep[i] = false;
        self.slow_frames[i] = 0;
        self.w[i] = self.inv_mass[i];
        self.woken.push(i as u32);
        self.moving.push(i as u32);
        prev[i] = x[i];
        v[i] = Vector3::zeros();
        for &c in &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize] {
            if !self.is_active[c as usize] {
                self.is_active[c as usize] = true;
                self.active.push(c);
                self.active_c.push(self.packed[c as usize]);
            }
        }
        self.w[i]
    }

    /// Wakes whichever of `i` and `j` sleeps; returns both inverse masses.
    pub fn wake_pair(
        &mut self,
        i: usize,
        j: usize,
        x: &[Vector3<f32>],
        prev: &mut [Vector3<f32>],
        v: &mut [Vector3<f32>],
    ) -> (f32, f32) {
        for k in [i, j] {
            if self.asleep[k] {
                self.wake(k, x, prev, v);
            }
        }
        (self.w[i], self.w[j])
    }

    /// Puts particle `i` to sleep, remembering its constraints' errors.
    pub fn sleep(&mut self, i: usize, x: &[Vector3<f32>], v: &mut [Vector3<f32>]) {
        self.asleep[i] = true;
        v[i] = Vector3::zeros();
        for &c in &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize] {
            let c = c as usize;
            let p = self.packed[c];
            self.sleep_err[c] = (x[p.i as usize] - x[p.j as usize]).norm() - p.rest_m;
        }
    }
}

/// Integration constants of one substep.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Step {
    pub h: f32,
    pub inv_h: f32,
    pub inv_h2: f32,
    pub damp: f32,
    pub gravity_dv: f32,
    pub max_speed: f32,
}

/// Gravity, damping and the speed limit, then the position update, for
/// every particle that can move.
pub(crate) fn integrate(
    s: Step,
    moving: &[u32],
    x: &mut [Vector3<f32>],
    prev: &mut [Vector3<f32>],
    v: &mut [Vector3<f32>],
) {
    let vmax2 = s.max_speed * s.max_speed;
    for &i in moving {
        let i = i as usize;
        let mut vi = v[i];
        vi.z -= s.gravity_dv;
        vi *= s.damp;
        let s2 = vi.norm_squared();
        if s2 > vmax2 {
            vi *= s.max_speed / s2.sqrt();
        }
        prev[i] = x[i];
        x[i] += vi * s.h;
    }
}

/// Long-range attachments: no particle farther from the held one `g` than
/// `tether_m` (its distance along the cloth at rest).
pub(crate) fn tethers(g: usize, tether_m: &[f32], moving: &[u32], x: &mut [Vector3<f32>]) {
    let xg = x[g];
    for &i in moving {
        let (i, len) = (i as usize, tether_m[i as usize]);
        let d = x[i] - xg;
        let l2 = d.norm_squared();
        if l2 > len * len {
            x[i] = xg + d * (len / l2.sqrt());
        }
    }
}

/// One Gauss-Seidel pass over the active distance constraints (XPBD, one
/// iteration, so the multiplier starts at zero). Returns the number solved.
pub(crate) fn constraints(
    sleep: &mut Sleep,
    inv_h2: f32,
    wake_m: f32,
    x: &mut [Vector3<f32>],
    prev: &mut [Vector3<f32>],
    v: &mut [Vector3<f32>],
) -> usize {
    let mut idx = 0;
    while idx < sleep.active_c.len() {
        let c = sleep.active_c[idx];
        let ci = sleep.active[idx] as usize;
        idx += 1;
        let (i, j) = (c.i as usize, c.j as usize);
        let d = x[i] - x[j];
        let len = d.norm();
        if len < 1e-9 {
            continue;
        }
        let err = len - c.rest_m;
        let (mut wi, mut wj) = (sleep.w[i], sleep.w[j]);
        if (wi == 0.0 || wj == 0.0) && (err - sleep.sleep_err[ci]).abs() > wake_m {
            (wi, wj) = sleep.wake_pair(i, j, x, prev, v);
        }
        let wsum = wi + wj;
        if wsum == 0.0 {
            continue;
        }
        // One division: the multiplier's change over the length.
        let corr = d * (-err / ((wsum + c.compliance * inv_h2) * len));
        x[i] += corr * wi;
        x[j] -= corr * wj;
    }
    sleep.active.len()
}

/// Contact parameters of self-collision.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Contact {
    pub distance_m: f32,
    pub friction: f32,
    pub wake_m: f32,
}

/// One pass over the self-collision pairs: push apart to the contact
/// distance, then cancel relative tangential motion up to `mu x penetration`.
pub(crate) fn pairs(
    pairs: &[(u32, u32)],
    k: Contact,
    sleep: &mut Sleep,
    x: &mut [Vector3<f32>],
    prev: &mut [Vector3<f32>],
    v: &mut [Vector3<f32>],
) {
    let d0 = k.distance_m;
    let d02 = d0 * d0;
    for &(a, b) in pairs {
        let (i, j) = (a as usize, b as usize);
        let (mut wi, mut wj) = (sleep.w[i], sleep.w[j]);
        if wi == 0.0 && wj == 0.0 && !(sleep.asleep[i] ^ sleep.asleep[j]) {
            continue;
        }
        let d = x[i] - x[j];
        let dist2 = d.norm_squared();
        if dist2 >= d02 {
            continue;
        }
        let dist = dist2.sqrt();
        let pen = d0 - dist;
        if (wi == 0.0 || wj == 0.0) && pen > k.wake_m {
            (wi, wj) = sleep.wake_pair(i, j, x, prev, v);
        }
        let wsum = wi + wj;
        if wsum == 0.0 {
            continue;
        }
        let nrm = if dist > 1e-9 { d / dist } else { Vector3::z() };
        let push = nrm * (pen / wsum);
        x[i] += push * wi;
        x[j] -= push * wj;
        let rel = (x[i] - prev[i]) - (x[j] - prev[j]);
        let tan = rel - nrm * rel.dot(&nrm);
        let tl = tan.norm();
        if tl > 1e-12 {
            let f = (k.friction * pen / tl).min(1.0) / wsum;
            x[i] -= tan * (f * wi);
            x[j] += tan * (f * wj);
        }
    }
}

/// Table contact with friction, then velocities from positions, for every
/// particle that can move (and the held one's velocity).
pub(crate) fn table_and_velocities(
    s: Step,
    rest_height_m: f32,
    friction: f32,
    moving: &[u32],
    held: Option<usize>,
    x: &mut [Vector3<f32>],
    prev: &[Vector3<f32>],
    v: &mut [Vector3<f32>],
) {
    for &i in moving {
        let i = i as usize;
        if x[i].z < rest_height_m {
            let pen = rest_height_m - x[i].z;
            x[i].z = rest_height_m;
            let (tx, ty) = (x[i].x - prev[i].x, x[i].y - prev[i].y);
            let tl = (tx * tx + ty * ty).sqrt();
            if tl > 1e-12 {
                let f = (friction * pen / tl).min(1.0);
                x[i].x -= tx * f;
                x[i].y -= ty * f;
            }
        }
        v[i] = (x[i] - prev[i]) * s.inv_h;
    }
    if let Some(g) = held {
        v[g] = (x[g] - prev[g]) * s.inv_h;
    }
}

/// How many independent sweeps the constraint order interleaves.
const SWEEPS: usize = 4;

/// The solver's view of the cloth's constraints, with each kind's compliance.
///
/// The topology lists constraints row by row. Gauss-Seidel in that order is
/// one long chain of dependent updates (each reads the particle the last one
/// moved), which runs at the latency of a square root and two divisions per
/// constraint. We cut the list into `SWEEPS` runs of consecutive rows and
/// interleave them: each run still sweeps its rows in order, and the
/// processor overlaps the runs, which touch different particles.
pub(crate) fn pack(cloth: &Cloth, stretch: f32, shear: f32, bend: f32) -> Vec<Packed> {
    let rows: Vec<Packed> = cloth
        .constraints()
        .iter()
        .map(|c| Packed {
            i: c.i,
            j: c.j,
            rest_m: c.rest_m,
            compliance: match c.kind {
                ConstraintKind::Stretch => stretch,
                ConstraintKind::Shear => shear,
                ConstraintKind::Bend => bend,
            },
        })
        .collect();
    let run = rows.len().div_ceil(SWEEPS);
    let rows = &rows;
    (0..run).flat_map(|k| (0..SWEEPS).filter_map(move |r| rows.get(r * run + k).copied())).collect()
}

/// Rest distance along the cloth from particle `g` to every particle (m):
/// straight-line for grids (convex), shortest path over the mesh's stretch
/// edges for garments, whose outlines are concave.
pub(crate) fn tether_lengths(cloth: &Cloth, g: usize) -> Vec<f32> {
    let rest = cloth.rest_xy();
    if cloth.grid().is_some() {
        return rest.iter().map(|p| (p - rest[g]).norm()).collect();
    }
    let n = cloth.len();
    let mut adj: Vec<Vec<(usize, f32)>> = vec![Vec::new(); n];
    for c in cloth.constraints().iter().filter(|c| c.kind == ConstraintKind::Stretch) {
        let (i, j) = (c.i as usize, c.j as usize);
        adj[i].push((j, c.rest_m));
        adj[j].push((i, c.rest_m));
    }
    let mut dist = vec![f32::INFINITY; n];
    let mut heap = std::collections::BinaryHeap::new();
    dist[g] = 0.0;
    // Distances as micrometres in the heap key so that it is totally ordered.
    heap.push(std::cmp::Reverse((0u32, g)));
    while let Some(std::cmp::Reverse((d_um, i))) = heap.pop() {
        if d_um as f32 * 1e-6 > dist[i] + 1e-6 {
            continue;
        }
        for &(j, l) in &adj[i] {
            let nd = dist[i] + l;
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(std::cmp::Reverse(((nd * 1e6) as u32, j)));
            }
        }
    }
    dist.iter().zip(rest).map(|(&d, p)| if d.is_finite() { d } else { (p - rest[g]).norm() }).collect()
}
