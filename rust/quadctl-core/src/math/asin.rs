//! `asin`, from one polynomial on `[0, 1/4]`.
//!
//! `asin s = s + s w A(w)` with `w = s^2`, `A` of degree 12 (coefficients fitted by
//! benches/fit_math_kernels.py) for `0 <= s <= 1/2`. For `|x| < 1/2` that is the result with
//! `w = x^2`. For `1/2 <= |x| <= 1`, `asin|x| = pi/2 - 2 asin(sqrt(w))` with
//! `w = (1 - |x|)/2` (exact): `sqrt(w)` is split as `s_hi + c`, `s_hi` its leading 21 bits (so
//! `s_hi^2` is exact) and `c = (w - s_hi^2) / (sqrt(w) + s_hi)`, and `pi/2 - 2 s_hi` is
//! rounded with its error recovered, so only the last addition rounds (the arrangement of
//! fdlibm's `asin`); `sqrt` is IEEE-754's correctly rounded square root.

use super::sqrt;

/// `pi / 2`, rounded.
const PIO2_HI: f64 = f64::from_bits(0x3FF9_21FB_5444_2D18);
/// `pi / 2 - PIO2_HI`, rounded.
const PIO2_LO: f64 = f64::from_bits(0x3C91_A626_3314_5C07);

/// `A(w)` of `asin s = s + s w A(w)`, `w = s^2`: `A0 + A1 w + ... + A12 w^12`.
const A0: f64 = 0.16666666666666763;
const A1: f64 = 0.07499999999970129;
const A2: f64 = 0.04464285717525453;
const A3: f64 = 0.030381942676892502;
const A4: f64 = 0.02237221585787934;
const A5: f64 = 0.017351596405951415;
const A6: f64 = 0.013981007190775168;
const A7: f64 = 0.011397389612823227;
const A8: f64 = 0.010788760076078138;
const A9: f64 = 0.003674375664799911;
const A10: f64 = 0.021785151660993072;
const A11: f64 = -0.021108718214428293;
const A12: f64 = 0.03269702464972222;

/// `w A(w)` for `0 <= w <= 1/4`, by Estrin's scheme.
#[inline(always)]
fn poly(w: f64) -> f64 {
    let w2 = w * w;
    let w4 = w2 * w2;
    let w8 = w4 * w4;
    let q0 = (A0 + A1 * w) + w2 * (A2 + A3 * w);
    let q1 = (A4 + A5 * w) + w2 * (A6 + A7 * w);
    let q2 = (A8 + A9 * w) + w2 * (A10 + A11 * w);
    w * ((q0 + w4 * q1) + w8 * (q2 + w4 * A12))
}

/// `asin x` for `|x| < 1/2`: `x + x w A(w)`, `w = x^2`.
#[inline(always)]
fn asin_small(x: f64) -> f64 {
    x + x * poly(x * x)
}

/// `asin |x|` for `1/2 <= |x| <= 1` (NaN beyond): `pi/2 - 2 (s_hi + c + s w A(w))` with
/// `w = (1 - |x|)/2`.
#[inline(always)]
fn asin_large(ax: f64) -> f64 {
    let w = (1.0 - ax) * 0.5;
    let p = poly(w);
    let s = sqrt(w);
    let s_hi = f64::from_bits(s.to_bits() & 0xFFFF_FFFF_0000_0000);
    // At |x| = 1, w = s = 0: c = 0 (and no 0/0).
    let c = (w - s_hi * s_hi) / if w == 0.0 { 1.0 } else { s + s_hi };
    let two_s_hi = 2.0 * s_hi;
    let u = PIO2_HI - two_s_hi;
    let u_err = (PIO2_HI - u) - two_s_hi;
    u + ((PIO2_LO - 2.0 * (c + s * p)) + u_err)
}

/// `asin x` (NaN outside `[-1, 1]`).
#[inline]
pub fn asin(x: f64) -> f64 {
    let ax = x.abs();
    if ax < 0.5 {
        asin_small(x)
    } else {
        asin_large(ax).copysign(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::test_support::ulps;

    #[test]
    fn agrees_with_libm_within_one_ulp() {
        let mut seed = 11u64;
        for i in 0..200_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            let x = match i % 3 {
                0 => 2.0 * u - 1.0,
                1 => 1.0 - u * 1e-6,
                _ => (2.0 * u - 1.0) * 1e-4,
            };
            let (a, l) = (asin(x), libm::asin(x));
            assert!(ulps(a, l) <= 1, "asin({x:e}) = {a:e}, libm {l:e}");
        }
    }

    #[test]
    fn special_values() {
        assert_eq!(asin(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(asin(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(asin(1.0), core::f64::consts::FRAC_PI_2);
        assert_eq!(asin(-1.0), -core::f64::consts::FRAC_PI_2);
        assert_eq!(asin(0.5), libm::asin(0.5));
        assert_eq!(asin(-0.5), -libm::asin(0.5));
        for tiny in [5e-324, -1e-300, 1e-9] {
            assert_eq!(asin(tiny), tiny);
        }
        for bad in [
            1.0 + f64::EPSILON,
            -1.5,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert!(asin(bad).is_nan(), "{bad}");
        }
    }
}
