//! A small seeded random number generator (SplitMix64) for reproducible sample sets.
//!
//! SplitMix64 is from Steele, Lea and Flood, "Fast Splittable Pseudorandom Number Generators"
//! (OOPSLA 2014); the constants are those of Vigna's reference implementation. It is written
//! here rather than taken from a crate so that a seed names the same sample set in every
//! version of sdfbake: general-purpose crates do not promise a stable stream across releases.

use glam::Vec3;

use crate::aabb::Aabb;

/// SplitMix64: 64 bits of state, one multiply-xorshift mix per output. Good enough for Monte
/// Carlo sampling; not for cryptography.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose stream is fixed by `seed`.
    #[must_use]
    pub const fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, from the top 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in `[0, n)` (`0` for `n == 0`). Uses Lemire's multiply-shift, whose bias
    /// (at most `n / 2^64`) is far below anything a sample set could show.
    pub fn below(&mut self, n: u64) -> u64 {
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }

    /// A point uniform in the box (the box must not be empty). Computed in f64, so the
    /// point never falls outside the closed box by rounding.
    pub fn point_in(&mut self, b: &Aabb) -> Vec3 {
        let lerp = |lo: f32, hi: f32, t: f64| (lo as f64 + (hi as f64 - lo as f64) * t) as f32;
        let x = lerp(b.min.x, b.max.x, self.next_f64());
        let y = lerp(b.min.y, b.max.y, self.next_f64());
        let z = lerp(b.min.z, b.max.z, self.next_f64());
        Vec3::new(x, y, z).clamp(b.min, b.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_published_stream_for_seed_zero() {
        // The first outputs of Vigna's splitmix64.c from state 0, the usual test vectors.
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(g.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn uniform_floats_fill_the_unit_interval_evenly() {
        let mut g = SplitMix64::new(7);
        let mut bins = [0u32; 10];
        let n = 100_000;
        for _ in 0..n {
            let u = g.next_f64();
            assert!((0.0..1.0).contains(&u));
            bins[(u * 10.0) as usize] += 1;
        }
        // Each bin expects 10_000 with standard deviation ~95: 6 sigma either way.
        for b in bins {
            assert!((b as i64 - 10_000).abs() < 600, "{bins:?}");
        }
        for _ in 0..1000 {
            assert!(g.below(3) < 3);
        }
        assert_eq!(g.below(0), 0);
    }

    #[test]
    fn points_stay_in_the_box() {
        let b = Aabb::new(Vec3::new(-1.0, 2.0, 3.0), Vec3::new(-0.5, 2.0, 4.0));
        let mut g = SplitMix64::new(1);
        for _ in 0..1000 {
            assert!(b.contains(g.point_in(&b)));
        }
    }
}
