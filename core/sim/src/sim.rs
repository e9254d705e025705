//! `Sim`: a cloth and the small-steps XPBD solver that moves it.
//!
//! Each 10 ms frame runs `substeps` substeps of: integrate (gravity,
//! damping, speed limit), tethers to a held particle, one pass over the
//! self-collision pairs (with cloth-on-cloth friction), one Gauss-Seidel
//! pass over the distance constraints (XPBD, compliance per kind), table
//! contact (with friction), and velocities from positions. Friction removes tangential motion up to
//! `mu x penetration` per substep, which is `mu g` of deceleration whatever
//! the substep count.
//!
//! Invariants, asserted by the tests on real folds: no NaN; no particle below
//! `rest_height_m` at the end of a frame; layers do not pass through each
//! other (every substep moves a particle less than a quarter of the contact
//! distance, so no particle can tunnel through a layer of particles at most
//! one spacing apart).
//!
//! Sleeping: a particle slower than `sleep_speed_mps` for `sleep_frames`
//! frames is frozen (not integrated, infinite mass) until a constraint or a
//! contact to an awake particle changes by more than `wake_violation_m` from
//! what it was when the particle fell asleep (a contact: penetrates by more).
//! Constraints between two sleepers are not visited. This makes a cloth at
//! rest free and confines the work of a fold to the part that moves.

use nalgebra::Vector3;

use crate::cloth::{Cloth, ClothSpec};
use crate::collision::PairList;
use crate::config::SimConfig;
use crate::error::SimError;
use crate::topology::ConstraintKind;

/// A particle held by the picker during one frame: it moves in a straight
/// line from `from_m` to `to_m` over the frame's substeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// The held particle.
    pub particle: usize,
    /// Its position at the start of the frame (m).
    pub from_m: Vector3<f32>,
    /// Its position at the end of the frame (m).
    pub to_m: Vector3<f32>,
}

/// What one frame did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameReport {
    /// The fastest particle's displacement over the frame divided by its length (m/s).
    pub max_speed_mps: f32,
    /// Particles awake at the end of the frame.
    pub awake: usize,
}

/// Work counters, for benchmarks and for seeing what a fold cost.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimStats {
    /// Frames simulated.
    pub frames: u64,
    /// Substeps simulated.
    pub substeps: u64,
    /// Distance-constraint projections.
    pub constraint_solves: u64,
    /// Self-collision pair checks.
    pub pair_checks: u64,
    /// Self-collision pair-list rebuilds.
    pub pair_rebuilds: u64,
}

#[derive(Debug, Clone, Copy)]
struct Packed {
    i: u32,
    j: u32,
    rest_m: f32,
    compliance: f32,
}

/// A cloth on the table and the solver state that moves it.
#[derive(Debug, Clone)]
pub struct Sim {
    config: SimConfig,
    cloth: Cloth,
    packed: Vec<Packed>,
    /// Constraint ids touching each particle (CSR: `adj_start[i]..adj_start[i + 1]`).
    adj_start: Vec<u32>,
    adj: Vec<u32>,
    prev: Vec<Vector3<f32>>,
    frame_start: Vec<Vector3<f32>>,
    w: Vec<f32>,
    asleep: Vec<bool>,
    slow_frames: Vec<u32>,
    active: Vec<u32>,
    is_active: Vec<bool>,
    /// Each constraint's error when one of its particles last fell asleep (m).
    sleep_err: Vec<f32>,
    /// Each particle's squared speed over the last frame (m^2/s^2).
    speed2: Vec<f32>,
    pairs: PairList,
    tether_from: Option<usize>,
    tether_m: Vec<f32>,
    time_s: f64,
    stats: SimStats,
}

impl Sim {
    /// Lays the cloth of `spec` flat on the table.
    pub fn new(config: SimConfig, spec: &ClothSpec) -> Result<Self, SimError> {
        config.validate()?;
        let cloth = Cloth::new(spec, config.rest_height_m, config.total_mass_kg)?;
        Ok(Self::with_cloth(config, cloth))
    }

    /// Simulates an existing cloth (its configuration must have been validated).
    pub fn with_cloth(config: SimConfig, cloth: Cloth) -> Self {
        let n = cloth.len();
        let compliance = |k: ConstraintKind| match k {
            ConstraintKind::Stretch => config.stretch_compliance_m_per_n,
            ConstraintKind::Shear => config.shear_compliance_m_per_n,
            ConstraintKind::Bend => config.bend_compliance_m_per_n,
        };
        let packed: Vec<Packed> = cloth
            .constraints()
            .iter()
            .map(|c| Packed { i: c.i, j: c.j, rest_m: c.rest_m, compliance: compliance(c.kind) })
            .collect();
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
        let m = packed.len();
        Self {
            prev: cloth.positions.clone(),
            frame_start: cloth.positions.clone(),
            w: cloth.inv_mass().to_vec(),
            asleep: vec![false; n],
            slow_frames: vec![0; n],
            active: Vec::with_capacity(m),
            is_active: vec![false; m],
            sleep_err: vec![0.0; m],
            speed2: vec![0.0; n],
            pairs: PairList::default(),
            tether_from: None,
            tether_m: Vec::new(),
            time_s: 0.0,
            stats: SimStats::default(),
            config,
            cloth,
            packed,
            adj_start,
            adj,
        }
    }

    /// The solver's configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The cloth.
    pub fn cloth(&self) -> &Cloth {
        &self.cloth
    }

    /// Replaces the particle positions (velocities become zero, all particles wake).
    pub fn set_positions(&mut self, positions: &[Vector3<f32>]) -> Result<(), SimError> {
        self.cloth.set_state(positions)?;
        self.wake_all();
        Ok(())
    }

    /// Puts the cloth back flat at its initial pose, awake, at time zero.
    pub fn reset(&mut self) {
        self.cloth.reset(self.config.rest_height_m);
        self.wake_all();
        self.time_s = 0.0;
    }

    /// Simulated time since the start (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Work done so far.
    pub fn stats(&self) -> SimStats {
        let mut s = self.stats;
        s.pair_rebuilds = self.pairs.rebuilds;
        s
    }

    /// How many particles moved faster than `speed_mps` over the last frame.
    pub fn moving_faster_than(&self, speed_mps: f32) -> usize {
        let s2 = speed_mps * speed_mps;
        self.speed2.iter().filter(|&&v| v >= s2).count()
    }

    /// Particles currently asleep.
    pub fn sleeping(&self) -> usize {
        self.asleep.iter().filter(|&&a| a).count()
    }

    fn wake_all(&mut self) {
        self.asleep.iter_mut().for_each(|a| *a = false);
        self.slow_frames.iter_mut().for_each(|s| *s = 0);
        self.pairs = PairList::default();
    }

    /// Advances one frame (`frame_dt_s`), with `grasp` held by the picker.
    pub fn step_frame(&mut self, grasp: Option<Grasp>) -> FrameReport {
        let cfg = &self.config;
        let n = self.cloth.len();
        let sub = cfg.substeps;
        let h = cfg.substep_dt_s();
        let inv_h = 1.0 / h;
        let inv_h2 = inv_h * inv_h;
        let damp = (1.0 - cfg.damping_per_s * h).max(0.0);
        let vmax2 = cfg.max_speed_mps * cfg.max_speed_mps;
        let gravity_dv = cfg.gravity_mps2 * h;
        let r = cfg.rest_height_m;
        let grasped = grasp.map(|g| g.particle).filter(|&p| p < n);

        self.frame_start.copy_from_slice(&self.cloth.positions);
        if let Some(g) = grasped {
            self.asleep[g] = false;
            self.slow_frames[g] = 0;
            if cfg.grasp_tethers && self.tether_from != Some(g) {
                self.tether_m = tether_lengths(&self.cloth, g);
                self.tether_from = Some(g);
            }
        }
        // Effective inverse masses and the constraints worth visiting.
        let inv_mass = self.cloth.inv_mass.as_slice();
        for i in 0..n {
            self.w[i] = if self.asleep[i] { 0.0 } else { inv_mass[i] };
        }
        if let Some(g) = grasped {
            self.w[g] = 0.0;
        }
        self.active.clear();
        for (k, c) in self.packed.iter().enumerate() {
            let on = !(self.asleep[c.i as usize] && self.asleep[c.j as usize]);
            self.is_active[k] = on;
            if on {
                self.active.push(k as u32);
            }
        }

        let mut wake = Waker {
            asleep: &mut self.asleep,
            slow_frames: &mut self.slow_frames,
            w: &mut self.w,
            inv_mass,
            active: &mut self.active,
            is_active: &mut self.is_active,
            adj_start: &self.adj_start,
            adj: &self.adj,
        };
        let x = &mut self.cloth.positions;
        let v = &mut self.cloth.velocities;
        let prev = &mut self.prev;
        let rest_xy = self.cloth.rest_xy.as_slice();

        for k in 0..sub {
            // 1. Integrate.
            for i in 0..n {
                if wake.w[i] == 0.0 {
                    continue;
                }
                let mut vi = v[i];
                vi.z -= gravity_dv;
                vi *= damp;
                let s2 = vi.norm_squared();
                if s2 > vmax2 {
                    vi *= cfg.max_speed_mps / s2.sqrt();
                }
                prev[i] = x[i];
                x[i] += vi * h;
            }
            if let Some(g) = grasp.filter(|g| g.particle < n) {
                let t = (k + 1) as f32 / sub as f32;
                prev[g.particle] = x[g.particle];
                x[g.particle] = g.from_m.lerp(&g.to_m, t);
            }
            // Tethers: nothing farther from the held particle than at rest.
            if let (Some(g), true) = (grasped, cfg.grasp_tethers) {
                let xg = x[g];
                for (i, &len) in self.tether_m.iter().enumerate() {
                    if wake.w[i] == 0.0 {
                        continue;
                    }
                    let d = x[i] - xg;
                    let l2 = d.norm_squared();
                    if l2 > len * len {
                        x[i] = xg + d * (len / l2.sqrt());
                    }
                }
            }
            // 3. Self-collision.
            if cfg.self_collision {
                if self.pairs.is_stale(x, cfg.collision_skin_m) {
                    self.pairs.rebuild(
                        x,
                        rest_xy,
                        cfg.contact_distance_m,
                        cfg.collision_skin_m,
                        cfg.self_collision_rest_filter_m,
                    );
                }
                let d0 = cfg.contact_distance_m;
                let d02 = d0 * d0;
                let mu = cfg.cloth_friction;
                for &(a, b) in &self.pairs.pairs {
                    let (i, j) = (a as usize, b as usize);
                    let (mut wi, mut wj) = (wake.w[i], wake.w[j]);
                    if wi == 0.0 && wj == 0.0 && !(wake.asleep[i] ^ wake.asleep[j]) {
                        continue;
                    }
                    let d = x[i] - x[j];
                    let dist2 = d.norm_squared();
                    if dist2 >= d02 {
                        continue;
                    }
                    let dist = dist2.sqrt();
                    let pen = d0 - dist;
                    if (wi == 0.0 || wj == 0.0) && pen > cfg.wake_violation_m {
                        if wake.asleep[i] {
                            wi = wake.wake(i, x, prev, v);
                        }
                        if wake.asleep[j] {
                            wj = wake.wake(j, x, prev, v);
                        }
                    }
                    let wsum = wi + wj;
                    if wsum == 0.0 {
                        continue;
                    }
                    let nrm = if dist > 1e-9 { d / dist } else { Vector3::z() };
                    let push = nrm * (pen / wsum);
                    x[i] += push * wi;
                    x[j] -= push * wj;
                    // Friction: cancel relative tangential motion up to mu * pen.
                    let rel = (x[i] - prev[i]) - (x[j] - prev[j]);
                    let tan = rel - nrm * rel.dot(&nrm);
                    let tl = tan.norm();
                    if tl > 1e-12 {
                        let f = (mu * pen / tl).min(1.0) / wsum;
                        x[i] -= tan * (f * wi);
                        x[j] += tan * (f * wj);
                    }
                }
                self.stats.pair_checks += self.pairs.pairs.len() as u64;
            }
            // 2. Distance constraints, one Gauss-Seidel pass over the active ones.
            let mut idx = 0;
            while idx < wake.active.len() {
                let c = self.packed[wake.active[idx] as usize];
                idx += 1;
                let (i, j) = (c.i as usize, c.j as usize);
                let d = x[i] - x[j];
                let len = d.norm();
                if len < 1e-9 {
                    continue;
                }
                let err = len - c.rest_m;
                let (mut wi, mut wj) = (wake.w[i], wake.w[j]);
                let ci = wake.active[idx - 1] as usize;
                if (wi == 0.0 || wj == 0.0) && (err - self.sleep_err[ci]).abs() > cfg.wake_violation_m {
                    if wake.asleep[i] {
                        wi = wake.wake(i, x, prev, v);
                    }
                    if wake.asleep[j] {
                        wj = wake.wake(j, x, prev, v);
                    }
                }
                let wsum = wi + wj;
                if wsum == 0.0 {
                    continue;
                }
                let dl = -err / (wsum + c.compliance * inv_h2);
                let corr = d * (dl / len);
                x[i] += corr * wi;
                x[j] -= corr * wj;
            }
            self.stats.constraint_solves += wake.active.len() as u64;
            // 4. Table contact with friction, then velocities.
            let mu = cfg.table_friction;
            for i in 0..n {
                if wake.w[i] == 0.0 {
                    continue;
                }
                if x[i].z < r {
                    let pen = r - x[i].z;
                    x[i].z = r;
                    let (tx, ty) = (x[i].x - prev[i].x, x[i].y - prev[i].y);
                    let tl = (tx * tx + ty * ty).sqrt();
                    if tl > 1e-12 {
                        let f = (mu * pen / tl).min(1.0);
                        x[i].x -= tx * f;
                        x[i].y -= ty * f;
                    }
                }
                v[i] = (x[i] - prev[i]) * inv_h;
            }
            if let Some(g) = grasped {
                v[g] = (x[g] - prev[g]) * inv_h;
            }
        }
        self.stats.substeps += sub as u64;
        self.stats.frames += 1;
        self.time_s += cfg.frame_dt_s as f64;

        // Sleep bookkeeping on the frame's displacement.
        let inv_dt = 1.0 / cfg.frame_dt_s;
        let sleep2 = cfg.sleep_speed_mps * cfg.sleep_speed_mps;
        let mut max2 = 0.0f32;
        let mut awake = 0;
        for i in 0..n {
            if self.asleep[i] {
                self.speed2[i] = 0.0;
                continue;
            }
            let s2 = (x[i] - self.frame_start[i]).norm_squared() * inv_dt * inv_dt;
            self.speed2[i] = s2;
            max2 = max2.max(s2);
            if s2 < sleep2 && Some(i) != grasped {
                self.slow_frames[i] += 1;
                if self.slow_frames[i] >= cfg.sleep_frames {
                    self.asleep[i] = true;
                    v[i] = Vector3::zeros();
                    // Remember how far each of its constraints is from rest
                    // now: only a change from this wakes it.
                    for &c in &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize] {
                        let c = c as usize;
                        let p = self.packed[c];
                        self.sleep_err[c] = (x[p.i as usize] - x[p.j as usize]).norm() - p.rest_m;
                    }
                    continue;
                }
            } else {
                self.slow_frames[i] = 0;
            }
            awake += 1;
        }
        FrameReport { max_speed_mps: max2.sqrt(), awake }
    }
}

/// Wakes sleeping particles mid-substep and brings their constraints in.
struct Waker<'a> {
    asleep: &'a mut [bool],
    slow_frames: &'a mut [u32],
    w: &'a mut [f32],
    inv_mass: &'a [f32],
    active: &'a mut Vec<u32>,
    is_active: &'a mut [bool],
    adj_start: &'a [u32],
    adj: &'a [u32],
}

impl Waker<'_> {
    /// Wakes particle `i`; returns its inverse mass.
    fn wake(&mut self, i: usize, x: &[Vector3<f32>], prev: &mut [Vector3<f32>], v: &mut [Vector3<f32>]) -> f32 {
        self.asleep[i] = false;
        self.slow_frames[i] = 0;
        self.w[i] = self.inv_mass[i];
        prev[i] = x[i];
        v[i] = Vector3::zeros();
        for &c in &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize] {
            if !self.is_active[c as usize] {
                self.is_active[c as usize] = true;
                self.active.push(c);
            }
        }
        self.w[i]
    }
}

/// Rest distance along the cloth from particle `g` to every particle (m):
/// straight-line for grids (convex), shortest path over the mesh's stretch
/// edges for garments, whose outlines are concave.
fn tether_lengths(cloth: &Cloth, g: usize) -> Vec<f32> {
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
    heap.push(std::cmp::Reverse((0u32, g)));
    // Distances as micrometres in the heap key so that it is totally ordered.
    while let Some(std::cmp::Reverse((d_um, i))) = heap.pop() {
        let d = d_um as f32 * 1e-6;
        if d > dist[i] + 1e-6 {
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
