//! The end-to-end tests across crates live in `tests/tests/`; this crate
//! has no code of its own. (The simulator's own tests are beside it, in
//! `core/sim/tests/`.)
