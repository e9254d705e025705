//! Seeded random streams: one ChaCha8 stream per purpose and position, so
//! that a resumed run draws exactly what the uninterrupted run drew.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64's finaliser.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream of `seed` at `path` (a purpose tag, then indices).
pub fn stream(seed: u64, path: &[u64]) -> ChaCha8Rng {
    let mut z = mix(seed.wrapping_add(0x9E37_79B9_7F4A_7C15));
    for &p in path {
        z = mix(z ^ p.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    }
    ChaCha8Rng::seed_from_u64(z)
}
