//! Random streams of the simulator: one seeded Xoshiro256++ per photon packet, so a result
//! depends only on the seed and the photon count, never on thread scheduling or batch layout.
//!
//! Why per photon: photon `k` of a run follows the same random path for every albedo (the path
//! stream never depends on weights), so neighbouring table cells share their noise and the tables
//! stay monotone in albedo (common random numbers). Russian roulette, whose use does depend on the
//! weight, draws from a separate counter-based hash so it cannot shift the path stream.

use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// SplitMix64's finaliser: a bijective 64-bit mix with full avalanche.
#[inline]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The key of photon `index` in a run seeded with `seed`.
#[inline]
pub(crate) fn photon_key(seed: u64, index: u64) -> u64 {
    mix64(seed ^ mix64(index.wrapping_add(0x9e37_79b9_7f4a_7c15)))
}

/// A uniform double in [0, 1) from the top 53 bits.
#[inline]
pub(crate) fn unit_f64(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The path stream of one photon.
pub(crate) struct PhotonRng {
    inner: Xoshiro256PlusPlus,
    key: u64,
    roulette_draws: u64,
}

impl PhotonRng {
    #[inline]
    pub(crate) fn new(key: u64) -> Self {
        Self {
            inner: Xoshiro256PlusPlus::seed_from_u64(key),
            key,
            roulette_draws: 0,
        }
    }

    /// Uniform in [0, 1).
    #[inline]
    pub(crate) fn uniform(&mut self) -> f64 {
        unit_f64(self.inner.next_u64())
    }

    /// Uniform in (0, 1]: safe for `ln`.
    #[inline]
    pub(crate) fn uniform_open0(&mut self) -> f64 {
        1.0 - self.uniform()
    }

    /// A roulette draw, independent of the path stream.
    #[inline]
    pub(crate) fn roulette(&mut self) -> f64 {
        self.roulette_draws += 1;
        unit_f64(mix64(
            self.key ^ mix64(self.roulette_draws.wrapping_mul(0xd1b5_4a32_d192_ed03)),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_differ_and_uniforms_are_in_range() {
        let mut seen = std::collections::HashSet::new();
        for i in 0..10_000 {
            assert!(seen.insert(photon_key(7, i)));
        }
        let mut rng = PhotonRng::new(photon_key(1, 2));
        let mut sum = 0.0;
        for _ in 0..100_000 {
            let u = rng.uniform();
            assert!((0.0..1.0).contains(&u));
            let v = rng.uniform_open0();
            assert!(v > 0.0 && v <= 1.0);
            sum += u;
        }
        // Mean of 1e5 uniforms: standard error 0.0009.
        assert!((sum / 100_000.0 - 0.5).abs() < 0.005);
    }
}
