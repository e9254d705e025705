//! The one error type of the record crate.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading or writing episodes and demonstrations.
#[derive(Debug, Error)]
pub enum RecordError {
    /// A file or folder could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's reason (in the message, not a separate
        /// source, so it is printed once).
        reason: std::io::Error,
    },
    /// A file exists but its content is not what it should be.
    #[error("{path}: {why}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        why: String,
    },
}

impl RecordError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |reason| RecordError::Io { path, reason }
    }

    pub(crate) fn invalid(path: impl Into<PathBuf>, why: impl Into<String>) -> Self {
        RecordError::Invalid { path: path.into(), why: why.into() }
    }
}
