//! The scalar math the model and the controllers evaluate, in `std` and `no_std` builds alike.
//!
//! `sin`, `cos`, `sincos`, `exp`, `tanh` and `asin` are the project's own kernels: pure
//! IEEE-754 double arithmetic in a fixed order (argument reduction, a polynomial,
//! reconstruction), no fused multiply-add, no target-specific instructions and no `std` calls,
//! so every target computes the same bits, and a firmware build and a desktop build of the same
//! controller compute bit-identical outputs from the same inputs. Where a kernel branches, it is
//! on the argument's range, between algorithms each of which is exact to well under an ulp, so
//! every result is a fixed function of the argument. The `_lanes` variants evaluate several
//! arguments at once (roll and pitch, the seven RBF nodes) with the same operations per lane,
//! which LLVM vectorises into SSE2 pairs; each lane is bit-identical to the scalar function.
//!
//! `sqrt` is IEEE-754's correctly rounded square root (the same bits from `f64::sqrt` and
//! `libm::sqrt`); `ln`, `round`, `acos`, `tan`, `atan2` and `floor` come from the `libm` crate
//! (not on the paper controller's hot path), and so do `sin` and `cos` for `|x| > 2^20`.
//!
//! Accuracy: the largest error in ulps of the exact result, measured against high-precision
//! values on at least 10^6 arguments per function and the edge cases (tests/test_math.py;
//! docs/performance.md has the domains and the method):
//!
//! | function | max error |
//! |---|---:|
//! | `sin` | 0.757 ulp |
//! | `cos` | 0.743 ulp |
//! | `exp` | 0.643 ulp (0.748 for subnormal results) |
//! | `tanh` | 0.747 ulp |
//! | `asin` | 0.657 ulp |
//!
//! `sincos_shifted` (`sin` and `cos` of `x + d` from those of `x`, for an RK4 stage's angles
//! and time) is within 2 ulps of the largest of the terms it adds and the result, for
//! `|d| <= SHIFT_LIMIT` (its unit tests, 400,000 arguments against the kernel at the exact sum).

mod asin;
mod dd;
mod exp;
mod shift;
mod trig;

/// Helpers of the kernels' unit tests.
#[cfg(test)]
pub(crate) mod test_support {
    /// Distance in ulps between two finite doubles (ordered through their bit patterns).
    pub fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    /// A uniform number in [0, 1) from a 64-bit LCG (test arguments, not the noise generator).
    pub fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub use asin::asin;
pub use exp::{exp, exp_lanes, tanh, tanh_lanes};
pub use shift::{sincos_shifted, SHIFT_LIMIT};
pub use trig::{cos, sin, sincos, sincos_lanes, FAST_LIMIT as SINCOS_FAST_LIMIT};

/// The correctly rounded square root (IEEE-754 requires it, so `std`'s instruction and the
/// `libm` crate's software version give the same bits).
#[inline]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrt(x)
    }
}

/// The natural logarithm (`libm`).
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// `acos x` (`libm`).
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}

/// `tan x` (`libm`).
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// `atan2(y, x)` (`libm`).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// The largest integer not above `x` (`libm`).
#[inline]
pub fn floor(x: f64) -> f64 {
    libm::floor(x)
}

/// `x` rounded to the nearest integer, halfway cases away from zero (`libm`).
#[inline]
pub fn round(x: f64) -> f64 {
    libm::round(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_is_the_correctly_rounded_one() {
        let mut seed = 13u64;
        for _ in 0..100_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = f64::from_bits(seed >> 2); // positive doubles of every magnitude
            assert_eq!(sqrt(x).to_bits(), libm::sqrt(x).to_bits(), "{x:e}");
        }
        assert!(sqrt(-1.0).is_nan());
        assert_eq!(sqrt(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn sin_and_cos_are_the_halves_of_sincos() {
        for x in [0.3, -2.0, 1e7, 1e-8] {
            assert_eq!((sin(x), cos(x)), sincos(x));
        }
    }
}
