//! The policies: `oracle`, `random-corner` and `replay`, which need no
//! network, and `Learned`, a trained Foldsformer.

mod foldsformer;
mod oracle;
mod random_corner;
mod replay;

pub use foldsformer::{Learned, PlaceRule};
pub use oracle::Oracle;
pub use random_corner::RandomCorner;
pub use replay::Replay;
