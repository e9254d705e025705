//! `SimConfig`: every parameter of the cloth solver, with its unit and default.

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// Parameters of the XPBD cloth solver.
///
/// Defaults follow SoftGym's Flex scene (SPEC section 3) where Flex has an
/// equivalent, translated to a small-steps XPBD solver: one constraint
/// iteration per substep, many substeps per 10 ms frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Length of one frame, the unit the picker moves in (s). Default 0.01, as Flex.
    pub frame_dt_s: f32,
    /// Solver substeps per frame; each runs one constraint iteration. Default 8.
    pub substeps: u32,
    /// Gravitational acceleration, pointing down (m/s^2). Default 9.8.
    pub gravity_mps2: f32,
    /// Total cloth mass, spread equally over the particles (kg). Default 0.0054, as SoftGym.
    pub total_mass_kg: f32,
    /// Height at which particles rest on the table: the particle radius (m). Default 0.005.
    pub rest_height_m: f32,
    /// Particle-particle contact distance: the layer thickness seen in depth (m). Default 0.01125.
    pub contact_distance_m: f32,
    /// Whether particles of the cloth collide with each other. Default true.
    pub self_collision: bool,
    /// Friction coefficient of cloth on the table (static and kinetic). Default 0.75.
    pub table_friction: f32,
    /// Friction coefficient of cloth on cloth (static and kinetic). Default 1.0.
    pub cloth_friction: f32,
    /// XPBD compliance of stretch constraints (m/N; 0 is inextensible). Default 0.
    pub stretch_compliance_m_per_n: f32,
    /// XPBD compliance of shear (diagonal) constraints (m/N). Default 1.0.
    pub shear_compliance_m_per_n: f32,
    /// XPBD compliance of bend (two-apart) constraints (m/N). Default 10.0.
    pub bend_compliance_m_per_n: f32,
    /// Linear velocity damping (1/s): velocities lose this fraction per second. Default 1.0.
    pub damping_per_s: f32,
    /// Largest particle speed; faster particles are slowed to it each substep (m/s). Default 2.0.
    pub max_speed_mps: f32,
    /// Particles slower than this over a frame may fall asleep (m/s). Default 0.02, as Flex.
    pub sleep_speed_mps: f32,
    /// Frames a particle must stay slow before it sleeps. Default 4.
    pub sleep_frames: u32,
    /// A sleeping particle wakes when a constraint to an awake particle is
    /// violated by more than this (m). Default 0.0002.
    pub wake_violation_m: f32,
    /// Extra search distance of the self-collision pair list; pairs are
    /// found again when two particles' displacements since the last search
    /// may differ by more than it (m). Default 0.006.
    pub collision_skin_m: f32,
    /// Self-collision ignores pairs closer than this in the rest pose (m).
    /// Default 0.019. SoftGym uses the contact distance (11.25 mm); we also
    /// leave out the pairs up to 19 mm apart at rest: each is joined by a
    /// bend constraint (12.5 mm), which resists the approach itself, or
    /// cannot meet without 20 % (knight's move, 14 mm), 36 % (two diagonals,
    /// 17.7 mm) or 40 % (three along a row, 18.75 mm) in-plane compression.
    /// A flat layer then has no pairs at all, and a fold's hinge can be as
    /// tight as the layer thickness allows.
    pub self_collision_rest_filter_m: f32,
    /// While a particle is held, no particle may be farther from it than
    /// along the cloth at rest (long-range attachments, Kim et al. 2012).
    /// They stand in for the many iterations Flex spends keeping a cloth
    /// hanging from one particle from stretching. Default true.
    pub grasp_tethers: bool,
    /// Slack of those tethers, as a fraction of each rest distance. Default
    /// 0.05: a cloth lifted 5 cm at a corner need not drag its far side in
    /// (inextensible, it would have to by h^2 / 2L, 4 mm at 30 cm); only gross
    /// stretch near the grasp is stopped.
    pub tether_slack: f32,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            frame_dt_s: 0.01,
            substeps: 8,
            gravity_mps2: 9.8,
            total_mass_kg: 0.0054,
            rest_height_m: 0.005,
            contact_distance_m: 0.01125,
            self_collision: true,
            table_friction: 0.75,
            cloth_friction: 1.0,
            stretch_compliance_m_per_n: 0.0,
            shear_compliance_m_per_n: 1.0,
            bend_compliance_m_per_n: 10.0,
            damping_per_s: 1.0,
            max_speed_mps: 2.0,
            sleep_speed_mps: 0.02,
            sleep_frames: 4,
            wake_violation_m: 0.0002,
            collision_skin_m: 0.006,
            self_collision_rest_filter_m: 0.019,
            grasp_tethers: true,
            tether_slack: 0.05,
        }
    }
}

impl SimConfig {
    /// The substep length (s).
    pub fn substep_dt_s(&self) -> f32 {
        self.frame_dt_s / self.substeps as f32
    }

    /// Checks every field; the error names the first bad one and its range.
    pub fn validate(&self) -> Result<(), SimError> {
        let positive = [
            ("frame_dt_s", self.frame_dt_s),
            ("total_mass_kg", self.total_mass_kg),
            ("rest_height_m", self.rest_height_m),
            ("contact_distance_m", self.contact_distance_m),
            ("max_speed_mps", self.max_speed_mps),
            ("collision_skin_m", self.collision_skin_m),
            ("self_collision_rest_filter_m", self.self_collision_rest_filter_m),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(SimError::InvalidConfig {
                    field,
                    value: value as f64,
                    why: "must be a finite number greater than zero",
                });
            }
        }
        let non_negative = [
            ("gravity_mps2", self.gravity_mps2),
            ("table_friction", self.table_friction),
            ("cloth_friction", self.cloth_friction),
            ("stretch_compliance_m_per_n", self.stretch_compliance_m_per_n),
            ("shear_compliance_m_per_n", self.shear_compliance_m_per_n),
            ("bend_compliance_m_per_n", self.bend_compliance_m_per_n),
            ("damping_per_s", self.damping_per_s),
            ("sleep_speed_mps", self.sleep_speed_mps),
            ("wake_violation_m", self.wake_violation_m),
            ("tether_slack", self.tether_slack),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SimError::InvalidConfig {
                    field,
                    value: value as f64,
                    why: "must be a finite number, zero or more",
                });
            }
        }
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(SimError::InvalidConfig {
                field: "substeps",
                value: self.substeps as f64,
                why: "must be between 1 and 1000",
            });
        }
        if self.sleep_frames == 0 {
            return Err(SimError::InvalidConfig { field: "sleep_frames", value: 0.0, why: "must be at least 1" });
        }
        if self.frame_dt_s > 0.1 {
            return Err(SimError::InvalidConfig {
                field: "frame_dt_s",
                value: self.frame_dt_s as f64,
                why: "must be at most 0.1 s",
            });
        }
        Ok(())
    }
}
