//! The one error type of the policy crate.

use thiserror::Error;

/// What can go wrong building, loading or running the network.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// A tensor operation failed (shapes, devices); candle's message says which.
    #[error("tensor operation {op}: {source}")]
    Candle {
        /// The layer or step, for example `block 3 cross-attention`.
        op: String,
        /// candle's error.
        source: candle_core::Error,
    },
    /// A configuration field is unusable.
    #[error("invalid configuration: {field} = {value}: {why}")]
    Config {
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// The allowed values.
        why: String,
    },
    /// An input of the wrong shape or with bad values.
    #[error("invalid input: {0}")]
    Input(String),
}

/// Attaches the operation's name to candle's errors.
pub(crate) trait Context<T> {
    fn ctx(self, op: &str) -> Result<T, PolicyError>;
}

impl<T> Context<T> for Result<T, candle_core::Error> {
    fn ctx(self, op: &str) -> Result<T, PolicyError> {
        self.map_err(|source| PolicyError::Candle { op: op.to_string(), source })
    }
}
