//! The policies that need no network: `oracle`, `random-corner`, `replay`.

mod oracle;
mod random_corner;
mod replay;

pub use oracle::Oracle;
pub use random_corner::RandomCorner;
pub use replay::Replay;
