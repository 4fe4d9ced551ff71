//! Seeded randomness. One ChaCha8 stream per *worker index* (never per thread), so a
//! seed gives identical results with any number of rayon threads.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The generator used everywhere in qgail.
pub type Rng = ChaCha8Rng;

/// Generator for the base `seed`.
pub fn rng(seed: u64) -> Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Independent stream `index` (an environment copy, a worker, a sample) derived from `seed`.
pub fn stream(seed: u64, index: u64) -> Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(index.wrapping_add(1));
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: u64 = stream(7, 0).random();
        let b: u64 = stream(7, 1).random();
        let a2: u64 = stream(7, 0).random();
        assert_ne!(a, b);
        assert_eq!(a, a2);
        let base: u64 = rng(7).random();
        assert_ne!(base, a);
    }
}
