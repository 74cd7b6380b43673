//! The counter-based Gaussian noise of Example 4.2 (docs/algorithm.md, section 7).
//!
//! Every draw is a pure function of `(seed, period, channel)`: runs are reproducible bit for
//! bit, any period can be regenerated alone, and an independent implementation (the Python
//! reference) produces the same sequence.

use crate::math::{cos, ln, sin, sqrt};

/// The SplitMix64 finaliser, applied to `x + golden gamma`.
#[inline]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform number in `[0, 1)` number `i` of the stream `seed`.
#[inline]
pub fn uniform(seed: u64, i: u64) -> f64 {
    (splitmix64(seed ^ splitmix64(i)) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal for control period `k` and channel `c` (0..6), by Box-Muller on the pair
/// `j = 3k + c/2`.
pub fn standard_normal(seed: u64, k: u64, c: usize) -> f64 {
    let j = 3 * k + (c as u64 / 2);
    let u1 = uniform(seed, 2 * j);
    let u2 = uniform(seed, 2 * j + 1);
    let radius = sqrt(-2.0 * ln(1.0 - u1));
    let angle = 2.0 * core::f64::consts::PI * u2;
    if c.is_multiple_of(2) {
        radius * cos(angle)
    } else {
        radius * sin(angle)
    }
}

/// A seed for run `index` of a batch derived from `base`: distinct, reproducible streams.
pub fn derive_seed(base: u64, index: u64) -> u64 {
    splitmix64(base ^ splitmix64(index.wrapping_add(0xA076_1D64_78BD_642F)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference_values() {
        // First outputs of the SplitMix64 generator seeded with 0 (state advanced by gamma each call).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn moments_of_the_normal() {
        let n = 60_000u64;
        let (mut sum, mut sq) = (0.0, 0.0);
        for k in 0..n / 6 {
            for c in 0..6 {
                let x = standard_normal(7, k, c);
                sum += x;
                sq += x * x;
            }
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.03, "variance {var}");
    }

    #[test]
    fn seeds_give_distinct_streams() {
        assert_eq!(standard_normal(1, 10, 3), standard_normal(1, 10, 3));
        assert_ne!(standard_normal(1, 10, 3), standard_normal(2, 10, 3));
        assert_ne!(derive_seed(5, 0), derive_seed(5, 1));
    }
}
