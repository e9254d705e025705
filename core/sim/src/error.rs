//! The one error type of the simulator crate.

use thiserror::Error;

/// Everything that can go wrong when a user describes a cloth, a camera, a
/// configuration or an action. Each variant names the offending input and its
/// value, and the message says what a valid value looks like.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A size, count or spacing that must be positive was not.
    #[error("{what} must be positive, got {value}: give a value greater than zero")]
    NotPositive {
        /// Which input, for example "particle spacing (m)".
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A number that must be finite was NaN or infinite.
    #[error("{what} must be a finite number, got {value}")]
    NotFinite {
        /// Which input, for example "rotation (deg)".
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A saved solver state (an archive's) that cannot be read back.
    #[error("the saved solver state cannot be read ({why}): the archive is damaged or of another version")]
    BadSolverState {
        /// What is wrong, in words.
        why: String,
    },
    /// A grid cloth needs at least two particles along each side.
    #[error("a grid cloth needs at least 2 x 2 particles, got {nx} x {ny}")]
    GridTooSmall {
        /// Particles along x.
        nx: usize,
        /// Particles along y.
        ny: usize,
    },
    /// A grid cloth too large to simulate or to fit any camera.
    #[error("a grid cloth of {nx} x {ny} particles is too large: at most {max} particles per side")]
    GridTooLarge {
        /// Particles along x.
        nx: usize,
        /// Particles along y.
        ny: usize,
        /// The largest allowed side.
        max: usize,
    },
    /// A garment outline that cannot be turned into a cloth.
    #[error("invalid garment outline: {why}")]
    InvalidOutline {
        /// What is wrong, in words.
        why: String,
    },
    /// A configuration field outside its allowed range.
    #[error("invalid configuration: {field} = {value}: {why}")]
    InvalidConfig {
        /// The field's name, as in the config struct.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        why: &'static str,
    },
    /// A text description (of a cloth, an action) that does not parse.
    #[error("cannot read {what} from {input:?}: {why}")]
    Parse {
        /// What was being read, for example "--cloth".
        what: &'static str,
        /// The text given.
        input: String,
        /// What the text should look like.
        why: String,
    },
    /// An image of the wrong size was given.
    #[error("{what} has {got} pixels, expected {expected}")]
    ImageSize {
        /// Which image.
        what: &'static str,
        /// Pixels given.
        got: usize,
        /// Pixels expected.
        expected: usize,
    },
    /// Two states that must describe the same cloth do not.
    #[error("states of different cloths: {a} and {b} particles")]
    ParticleCount {
        /// Particles in the first state.
        a: usize,
        /// Particles in the second state.
        b: usize,
    },
}

/// Checks that `value` is finite.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64, SimError> {
    if value.is_finite() { Ok(value) } else { Err(SimError::NotFinite { what, value }) }
}

/// Checks that `value` is finite and greater than zero.
pub(crate) fn positive(what: &'static str, value: f64) -> Result<f64, SimError> {
    let value = finite(what, value)?;
    if value > 0.0 { Ok(value) } else { Err(SimError::NotPositive { what, value }) }
}
