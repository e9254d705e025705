//! What can go wrong when streaming.

use thiserror::Error;

/// A streaming error: what failed, and what to do.
#[derive(Debug, Error)]
pub enum StreamError {
    /// `--rerun` was not understood.
    #[error("--rerun {input}: {why}; use off, save, save:PATH, spawn, connect, connect:URL or serve")]
    Target {
        /// What was given.
        input: String,
        /// Why it does not parse.
        why: String,
    },
    /// The Rerun SDK refused (a file cannot be written, a viewer cannot be
    /// started or reached, a port is taken).
    #[error("Rerun ({what}): {why}")]
    Rerun {
        /// What was being done.
        what: String,
        /// The SDK's message.
        why: String,
    },
}

impl StreamError {
    /// A Rerun SDK error while doing `what`.
    pub fn rerun(what: impl Into<String>) -> impl FnOnce(rerun::RecordingStreamError) -> Self {
        let what = what.into();
        move |e| Self::Rerun { what, why: e.to_string() }
    }
}
