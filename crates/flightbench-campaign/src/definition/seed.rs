//! Per-run random streams.
//!
//! Run `i` of a campaign with seed `s` draws from the ChaCha12 stream cipher keyed by `s`
//! (the key is `s` expanded by `rand_core`'s documented `seed_from_u64`), on stream `i`. Each
//! dispersion reads its uniform at a word position derived from its target path (64-bit FNV-1a
//! hash × 16 words), so a draw is a pure function of (campaign seed, run index, target path):
//! independent of workers, threads, shards, execution order and the other dispersions.
//! ChaCha is counter-based: positioning costs nothing and streams never overlap.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha12Rng;

/// The random stream of one run.
#[derive(Debug, Clone)]
pub struct RunRng {
    rng: ChaCha12Rng,
}

/// FNV-1a, 64 bit.
fn fnv1a(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl RunRng {
    /// The stream of run `index` of a campaign seeded with `campaign_seed`.
    pub fn new(campaign_seed: u64, index: u64) -> Self {
        let mut rng = ChaCha12Rng::seed_from_u64(campaign_seed);
        rng.set_stream(index);
        Self { rng }
    }

    /// A uniform in the open interval (0, 1) (53 random bits, centred in their cell) from the
    /// word position of `key`.
    pub fn uniform_for(&mut self, key: &str) -> f64 {
        self.rng.set_word_pos(u128::from(fnv1a(key)) << 4);
        let k = self.rng.next_u64() >> 11;
        (k as f64 + 0.5) / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_pure_functions_of_seed_index_and_key() {
        let a = RunRng::new(7, 3).uniform_for("uncertainty.d_cm");
        let mut r = RunRng::new(7, 3);
        let _ = r.uniform_for("plant.mass_scale");
        assert_eq!(r.uniform_for("uncertainty.d_cm"), a);
        assert_ne!(RunRng::new(7, 4).uniform_for("uncertainty.d_cm"), a);
        assert_ne!(RunRng::new(8, 3).uniform_for("uncertainty.d_cm"), a);
        assert!(a > 0.0 && a < 1.0);
    }
}
