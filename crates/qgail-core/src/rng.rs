//! Seeded randomness. One ChaCha8 stream per *worker index* (never per thread), so a
//! seed gives identical results with any number of rayon threads.
//!
//! [`RngState`] is a generator's exact position (seed, stream, word position): a checkpoint
//! that stores it resumes the same sequence of draws.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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

/// The exact position of an [`Rng`]. The 128-bit word position is kept as a decimal string,
/// so the state survives any JSON reader.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    pub word_pos: String,
}

impl RngState {
    /// Where `r` stands now.
    pub fn of(r: &Rng) -> Self {
        Self {
            seed: r.get_seed(),
            stream: r.get_stream(),
            word_pos: r.get_word_pos().to_string(),
        }
    }

    /// A generator at this position; fails only on a malformed word position.
    pub fn to_rng(&self) -> Result<Rng, String> {
        let pos: u128 = self
            .word_pos
            .parse()
            .map_err(|_| format!("RNG word position `{}` is not a number", self.word_pos))?;
        let mut r = ChaCha8Rng::from_seed(self.seed);
        r.set_stream(self.stream);
        r.set_word_pos(pos);
        Ok(r)
    }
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

    #[test]
    fn a_saved_state_continues_the_same_draws() {
        let mut r = stream(3, 9);
        for _ in 0..13 {
            let _: u32 = r.random();
        }
        let saved = serde_json::to_string(&RngState::of(&r)).unwrap();
        let want: Vec<u64> = (0..5).map(|_| r.random()).collect();
        let mut back = serde_json::from_str::<RngState>(&saved)
            .unwrap()
            .to_rng()
            .unwrap();
        let got: Vec<u64> = (0..5).map(|_| back.random()).collect();
        assert_eq!(got, want);
        let bad = RngState {
            word_pos: "x".into(),
            ..RngState::of(&r)
        };
        assert!(bad.to_rng().unwrap_err().contains("`x`"));
    }
}
