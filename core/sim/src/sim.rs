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
use crate::solver::{self, Contact, Sleep, Step};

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
    /// Candidate pairs the rebuilds examined.
    pub pair_candidates: u64,
}

/// The solver's state beyond the particles' positions: with them, what a
/// run continued from an archived step needs to go on exactly as the
/// original did (`Sim::solver_state`, `Sim::set_state`): velocities, the
/// last substep's positions, who sleeps and since when, and the
/// self-collision pair list as it was built (the order of its pairs moves
/// the result by millimetres). `to_bytes` is the archive's form of it.
#[derive(Debug, Clone)]
pub struct SolverState {
    velocities: Vec<Vector3<f32>>,
    previous: Vec<Vector3<f32>>,
    asleep: Vec<bool>,
    slow_frames: Vec<u32>,
    sleep_error_m: Vec<f32>,
    pairs: PairList,
}

impl SolverState {
    /// How many particles sleep.
    pub fn sleeping(&self) -> usize {
        self.asleep.iter().filter(|&&a| a).count()
    }

    /// The state as bytes (little-endian, versioned).
    pub fn to_bytes(&self) -> Vec<u8> {
        state_bytes(&self.velocities, &self.previous, &self.asleep, &self.slow_frames, &self.sleep_error_m, &self.pairs)
    }

    /// Reads back what `to_bytes` wrote.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, SimError> {
        let mut r = crate::state_bytes::Reader(bytes);
        let version = r.u8()?;
        if version != crate::state_bytes::VERSION {
            return Err(SimError::BadSolverState {
                why: format!("version {version}, this build reads version {}", crate::state_bytes::VERSION),
            });
        }
        let state = Self {
            velocities: r.v3s()?,
            previous: r.v3s()?,
            asleep: r.bools()?,
            slow_frames: r.u32s()?,
            sleep_error_m: r.f32s()?,
            pairs: PairList::read(&mut r)?,
        };
        if !r.0.is_empty() {
            return Err(SimError::BadSolverState { why: format!("{} bytes past its end", r.0.len()) });
        }
        Ok(state)
    }
}

/// `SolverState::to_bytes` of these fields.
fn state_bytes(
    velocities: &[Vector3<f32>],
    previous: &[Vector3<f32>],
    asleep: &[bool],
    slow_frames: &[u32],
    sleep_error_m: &[f32],
    pairs: &PairList,
) -> Vec<u8> {
    let mut w = crate::state_bytes::Writer(vec![crate::state_bytes::VERSION]);
    w.v3s(velocities);
    w.v3s(previous);
    w.bools(asleep);
    w.u32s(slow_frames);
    w.f32s(sleep_error_m);
    pairs.write(&mut w);
    w.0
}

/// A cloth on the table and the solver state that moves it.
#[derive(Debug, Clone)]
pub struct Sim {
    config: SimConfig,
    cloth: Cloth,
    sleep: Sleep,
    prev: Vec<Vector3<f32>>,
    frame_start: Vec<Vector3<f32>>,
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
        let packed = solver::pack(
            &cloth,
            config.stretch_compliance_m_per_n,
            config.shear_compliance_m_per_n,
            config.bend_compliance_m_per_n,
        );
        Self {
            sleep: Sleep::new(cloth.inv_mass(), packed),
            prev: cloth.positions.clone(),
            frame_start: cloth.positions.clone(),
            speed2: vec![0.0; cloth.len()],
            pairs: PairList::default(),
            tether_from: None,
            tether_m: Vec::new(),
            time_s: 0.0,
            stats: SimStats::default(),
            config,
            cloth,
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

    /// The solver's state beyond the positions (see `SolverState`).
    pub fn solver_state(&self) -> SolverState {
        SolverState {
            velocities: self.cloth.velocities.clone(),
            previous: self.prev.clone(),
            asleep: self.sleep.asleep.clone(),
            slow_frames: self.sleep.slow_frames.clone(),
            sleep_error_m: self.sleep.sleep_err.clone(),
            pairs: self.pairs.clone(),
        }
    }

    /// `solver_state().to_bytes()` without copying the state first (what an
    /// archive writes after every step).
    pub fn solver_state_bytes(&self) -> Vec<u8> {
        let s = &self.sleep;
        state_bytes(&self.cloth.velocities, &self.prev, &s.asleep, &s.slow_frames, &s.sleep_err, &self.pairs)
    }

    /// Replaces the whole state, as `solver_state` and the positions gave it
    /// (an archived step's): the run goes on as the original did.
    pub fn set_state(&mut self, positions: &[Vector3<f32>], state: &SolverState) -> Result<(), SimError> {
        let n = self.cloth.len();
        for len in [state.velocities.len(), state.previous.len(), state.asleep.len(), state.slow_frames.len()] {
            if len != n {
                return Err(SimError::ParticleCount { a: len, b: n });
            }
        }
        if state.sleep_error_m.len() != self.sleep.sleep_err.len() {
            return Err(SimError::BadSolverState {
                why: format!(
                    "{} constraints, this cloth has {}",
                    state.sleep_error_m.len(),
                    self.sleep.sleep_err.len()
                ),
            });
        }
        state.pairs.check(n).map_err(|why| SimError::BadSolverState { why })?;
        self.cloth.set_state(positions)?;
        self.cloth.velocities.copy_from_slice(&state.velocities);
        self.prev.copy_from_slice(&state.previous);
        self.sleep.asleep.copy_from_slice(&state.asleep);
        self.sleep.slow_frames.copy_from_slice(&state.slow_frames);
        self.sleep.sleep_err.copy_from_slice(&state.sleep_error_m);
        self.sleep.woken.clear();
        self.pairs = state.pairs.clone();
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
        s.pair_candidates = self.pairs.candidates;
        s
    }

    /// How many particles moved faster than `speed_mps` over the last frame.
    pub fn moving_faster_than(&self, speed_mps: f32) -> usize {
        let s2 = speed_mps * speed_mps;
        self.speed2.iter().filter(|&&v| v >= s2).count()
    }

    /// Particles currently asleep.
    pub fn sleeping(&self) -> usize {
        self.sleep.asleep.iter().filter(|&&a| a).count()
    }

    fn wake_all(&mut self) {
        self.sleep.wake_all();
        self.pairs = PairList::default();
    }

    /// Advances one frame (`frame_dt_s`), with `grasp` held by the picker.
    pub fn step_frame(&mut self, grasp: Option<Grasp>) -> FrameReport {
        let cfg = self.config.clone();
        let grasp = grasp.filter(|g| g.particle < self.cloth.len());
        let held = grasp.map(|g| g.particle);
        let h = cfg.substep_dt_s();
        let step = Step {
            h,
            inv_h: 1.0 / h,
            inv_h2: 1.0 / (h * h),
            damp: (1.0 - cfg.damping_per_s * h).max(0.0),
            gravity_dv: cfg.gravity_mps2 * h,
            max_speed: cfg.max_speed_mps,
        };
        let contact =
            Contact { distance_m: cfg.contact_distance_m, friction: cfg.cloth_friction, wake_m: cfg.wake_violation_m };
        if let Some(g) = held.filter(|&g| cfg.grasp_tethers && self.tether_from != Some(g)) {
            self.tether_m = solver::tether_lengths(&self.cloth, g);
            self.tether_m.iter_mut().for_each(|l| *l *= 1.0 + cfg.tether_slack);
            self.tether_from = Some(g);
        }
        self.frame_start.copy_from_slice(&self.cloth.positions);
        self.sleep.begin_frame(held);
        if !cfg.self_collision {
            self.sleep.woken.clear();
        }

        // Take the state out of the cloth so that the kernels can borrow it freely.
        let mut x = std::mem::take(&mut self.cloth.positions);
        let mut v = std::mem::take(&mut self.cloth.velocities);
        let prev = &mut self.prev;
        for k in 0..cfg.substeps {
            solver::integrate(step, &self.sleep.moving, &mut x, prev, &mut v);
            if let Some(g) = grasp {
                let t = (k + 1) as f32 / cfg.substeps as f32;
                prev[g.particle] = x[g.particle];
                x[g.particle] = g.from_m.lerp(&g.to_m, t);
                if cfg.grasp_tethers {
                    solver::tethers(g.particle, &self.tether_m, &self.sleep.moving, &mut x);
                }
            }
            if cfg.self_collision {
                let rest = self.cloth.rest_xy();
                if self.pairs.is_stale(&x, cfg.collision_skin_m) {
                    self.pairs.rebuild(
                        &x,
                        rest,
                        &self.sleep.asleep,
                        cfg.contact_distance_m,
                        cfg.collision_skin_m,
                        cfg.self_collision_rest_filter_m,
                    );
                    self.sleep.woken.clear();
                }
                self.pairs.add_woken(&self.sleep.woken, &x, rest, &self.sleep.asleep);
                self.sleep.woken.clear();
                solver::pairs(&self.pairs.pairs, contact, &mut self.sleep, &mut x, prev, &mut v);
                self.stats.pair_checks += self.pairs.pairs.len() as u64;
                self.pairs.add_woken(&self.sleep.woken, &x, rest, &self.sleep.asleep);
                self.sleep.woken.clear();
            }
            let solved = solver::constraints(&mut self.sleep, step.inv_h2, cfg.wake_violation_m, &mut x, prev, &mut v);
            self.stats.constraint_solves += solved as u64;
            solver::table_and_velocities(
                step,
                cfg.rest_height_m,
                cfg.table_friction,
                &self.sleep.moving,
                held,
                &mut x,
                prev,
                &mut v,
            );
        }
        self.stats.substeps += cfg.substeps as u64;
        self.stats.frames += 1;
        self.time_s += cfg.frame_dt_s as f64;
        let report = self.end_frame(&x, &mut v, held);
        self.cloth.positions = x;
        self.cloth.velocities = v;
        report
    }

    /// Sleep bookkeeping on the frame's displacement.
    fn end_frame(&mut self, x: &[Vector3<f32>], v: &mut [Vector3<f32>], held: Option<usize>) -> FrameReport {
        let cfg = &self.config;
        let inv_dt = 1.0 / cfg.frame_dt_s;
        let sleep2 = cfg.sleep_speed_mps * cfg.sleep_speed_mps;
        let mut max2 = 0.0f32;
        let mut awake = 0;
        for i in 0..x.len() {
            if self.sleep.asleep[i] {
                self.speed2[i] = 0.0;
                continue;
            }
            let s2 = (x[i] - self.frame_start[i]).norm_squared() * inv_dt * inv_dt;
            self.speed2[i] = s2;
            max2 = max2.max(s2);
            if s2 < sleep2 && Some(i) != held {
                self.sleep.slow_frames[i] += 1;
                if self.sleep.slow_frames[i] >= cfg.sleep_frames {
                    self.sleep.sleep(i, x, v);
                    continue;
                }
            } else {
                self.sleep.slow_frames[i] = 0;
            }
            awake += 1;
        }
        FrameReport { max_speed_mps: max2.sqrt(), awake }
    }
}
