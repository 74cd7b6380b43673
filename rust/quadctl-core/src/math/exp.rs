//! `exp` and `tanh`, from one reduction and one polynomial.
//!
//! 1. Reduction: `k = round(x / ln 2)` (by the `1.5 2^52` shift) and `r = x - k ln 2` as a
//!    double-double `r + r_lo`, with `ln 2 = LN2_HI + LN2_LO` and `LN2_HI` on 32 bits, so
//!    that `x - k LN2_HI` is exact; `|r| <= ln(2)/2`.
//! 2. Polynomial: `e^r = 1 + r + r^2 E(r)`, `E` of degree 11 (coefficients fitted by
//!    benches/fit_math_kernels.py, weighted for the relative error of `e^r - 1`, so the same
//!    polynomial serves `exp` and `tanh`). No table, no division.
//! 3. Reconstruction: `exp x = 2^k e^r`, the power of two built from the bits of `k` and
//!    applied in two halves (`2^k1 2^k2`), so that results in the subnormal range round once
//!    and overflow gives infinity, without branches.
//!
//! `tanh x` for `|x| < 1/2` is the odd polynomial `x + x^3 T(x^2)`, `T` of degree 9. Beyond,
//! `tanh |x| = E / (E + 2)` with `E = e^(2|x|) - 1 = (2^k - 1) + 2^k (e^r - 1)` kept as a
//! double-double; the quotient is refined once with the exact residual `E - q (E + 2)`
//! ([`two_prod`]), so it is one rounding away from the quotient of the double-doubles. (That
//! path is accurate for small `|x|` too, but three times the work of the polynomial, which is
//! what the controllers' sigmoids mostly need.) From `|x| >= 19.1` on, where the quotient is
//! exactly 1, `tanh x` is the sign of `x`: a sigmoid saturated by a wound-up integral costs a
//! comparison.

use super::dd::{fast_two_sum, two_prod, two_sum};
use super::trig::SHIFT;

/// `1 / ln 2`, rounded.
const LOG2_E: f64 = f64::from_bits(0x3FF7_1547_652B_82FE);
/// The leading 32 bits of `ln 2`: `k LN2_HI` is exact for `|k| < 2^21`.
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
/// `ln 2 - LN2_HI`, rounded.
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
/// `2^52 + 1023`: adding it to an integer `k` puts the biased exponent of `2^k` in the low
/// bits.
const POW2_BIAS: f64 = 4_503_599_627_371_519.0;
/// Above it `exp` overflows (`exp(709.79) > f64::MAX`); arguments are clamped to it.
const EXP_HIGH: f64 = 710.0;
/// Below it `exp` rounds to zero (`exp(-745.2) < 2^-1075`); arguments are clamped to it.
const EXP_LOW: f64 = -746.0;
/// `tanh x` rounds to 1 for `|x| > 19.1`; arguments are clamped to this.
const TANH_HIGH: f64 = 22.0;
/// From here on `tanh |x|` is 1 as a double (`1 - tanh x = 2 / (e^(2x) + 1) < 2^-54` for
/// `x > 55 ln(2) / 2 = 19.0615...`), and the quotient path returns exactly 1 (tested): a
/// saturated sigmoid (an integral that has wound up) takes the sign alone.
const TANH_ONE: f64 = 19.1;

/// `E(r)` of `e^r = 1 + r + r^2 E(r)`, `E0 + E1 r + ... + E11 r^11`.
const E0: f64 = 0.5;
const E1: f64 = 0.16666666666666669;
const E2: f64 = 0.04166666666666668;
const E3: f64 = 0.008333333333331656;
const E4: f64 = 0.0013888888888876209;
const E5: f64 = 0.00019841269846143574;
const E6: f64 = 2.480158734590295e-05;
const E7: f64 = 2.755731320678561e-06;
const E8: f64 = 2.755725232968355e-07;
const E9: f64 = 2.5055343965959995e-08;
const E10: f64 = 2.0919318018816903e-09;
const E11: f64 = 1.554766160970602e-10;

/// `T(z)` of `tanh x = x + x^3 T(x^2)`, `|x| < 1/2`: `T0 + T1 z + ... + T9 z^9`.
const T0: f64 = -0.3333333333333317;
const T1: f64 = 0.13333333333301312;
const T2: f64 = -0.05396825394645415;
const T3: f64 = 0.02186948780071067;
const T4: f64 = -0.008863221247726292;
const T5: f64 = 0.00359195593196332;
const T6: f64 = -0.0014545010999852583;
const T7: f64 = 0.0005833423623840623;
const T8: f64 = -0.00021791031742140403;
const T9: f64 = 5.6864500482327886e-05;
/// Where `tanh` changes from the polynomial to the quotient.
const TANH_SMALL: f64 = 0.5;

/// `x - k ln 2 = r + r_lo` and `k` (as a double), for `|x| <= 746`.
#[inline(always)]
fn reduce(x: f64) -> (f64, f64, f64) {
    let k = (x * LOG2_E + SHIFT) - SHIFT;
    // Exact: k LN2_HI is, and x is within a factor 2 of it (Sterbenz) or k = 0.
    let hi = x - k * LN2_HI;
    let k_lo = k * LN2_LO;
    let r = hi - k_lo;
    (r, (hi - r) - k_lo, k)
}

/// `r^2 E(r) = e^r - 1 - r` for `|r| <= ln(2)/2`, by Estrin's scheme.
#[inline(always)]
fn poly(r: f64) -> f64 {
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let q0 = (E0 + E1 * r) + r2 * (E2 + E3 * r);
    let q1 = (E4 + E5 * r) + r2 * (E6 + E7 * r);
    let q2 = (E8 + E9 * r) + r2 * (E10 + E11 * r);
    r2 * ((q0 + r4 * q1) + r8 * q2)
}

/// `2^k` for an integer `k` in `[-1022, 1023]` held in a double.
#[inline(always)]
fn pow2(k: f64) -> f64 {
    f64::from_bits((k + POW2_BIAS).to_bits() << 52)
}

/// `e^x`, without branches.
#[inline(always)]
pub(crate) fn exp_fast(x: f64) -> f64 {
    // NaN passes through.
    let x = x.clamp(EXP_LOW, EXP_HIGH);
    let (r, r_lo, k) = reduce(x);
    let t = poly(r);
    // e^(r + r_lo) = 1 + r + t + r_lo (1 + r), with 1 + r rounded and its error recovered.
    let one_r = 1.0 + r;
    let p = one_r + (((1.0 - one_r) + r) + (t + r_lo * one_r));
    // k in [-1076, 1024]: two halves, each a normal power of two.
    let k1 = (k * 0.5 + SHIFT) - SHIFT;
    p * pow2(k1) * pow2(k - k1)
}

/// `e^x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    exp_fast(x)
}

/// `e^(x_i)` for every lane: bit-identical to [`exp`] lane by lane.
#[inline(always)]
pub fn exp_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = exp_fast(x[i]);
    }
    out
}

/// `tanh x` for `|x| < 1/2`: `x + x z T(z)`, `z = x^2`, by Estrin's scheme (on `|x|`, the
/// sign copied at the end, so that `tanh(-0) = -0`).
#[inline(always)]
fn tanh_small(x: f64) -> f64 {
    let ax = x.abs();
    let z = ax * ax;
    let z2 = z * z;
    let z4 = z2 * z2;
    let q0 = (T0 + T1 * z) + z2 * (T2 + T3 * z);
    let q1 = (T4 + T5 * z) + z2 * (T6 + T7 * z);
    let q2 = T8 + T9 * z;
    (ax + ax * (z * ((q0 + z4 * q1) + (z4 * z4) * q2))).copysign(x)
}

/// `tanh x` for any `x` (used for `|x| >= 1/2`), without branches.
#[inline(always)]
fn tanh_quotient(x: f64) -> f64 {
    let ax = x.abs();
    let y = 2.0 * if ax > TANH_HIGH { TANH_HIGH } else { ax };
    let (r, r_lo, k) = reduce(y);
    // e^(r + r_lo) - 1 = p_hi + p_lo (|r| >= |t|, so Fast2Sum applies).
    let t = poly(r) + r_lo * (1.0 + r);
    let (p_hi, p_lo) = fast_two_sum(r, t);
    // E = e^y - 1 = (2^k - 1) + 2^k (p_hi + p_lo); k in [0, 64], 2^k - 1 exact and (for
    // k >= 1) larger in exponent than 2^k p_hi, which is at most 0.42 2^k.
    let s = pow2(k);
    let (e_hi, e) = fast_two_sum(s - 1.0, s * p_hi);
    let e_lo = e + s * p_lo;
    // tanh = E / (E + 2).
    let (d_hi, d_e) = two_sum(2.0, e_hi);
    let d_lo = d_e + e_lo;
    let inv = 1.0 / d_hi;
    let q0 = e_hi * inv;
    // One correction with the exact residual E - q0 D (e_hi - m is exact: m is close to e_hi).
    let (m, m_e) = two_prod(q0, d_hi);
    let residual = ((e_hi - m) - m_e) + (e_lo - q0 * d_lo);
    (q0 + residual * inv).copysign(x)
}

/// `tanh x`.
#[inline]
pub fn tanh(x: f64) -> f64 {
    let ax = x.abs();
    if ax < TANH_SMALL {
        tanh_small(x)
    } else if ax < TANH_ONE || x.is_nan() {
        tanh_quotient(x)
    } else {
        1.0f64.copysign(x)
    }
}

/// `tanh x_i` for every lane: bit-identical to [`tanh`] lane by lane (vectorised; when some
/// lane needs the quotient, both paths run and each lane takes its own).
#[inline]
pub fn tanh_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for i in 0..N {
        let ax = x[i].abs();
        out[i] = if ax < TANH_ONE {
            tanh_small(x[i])
        } else {
            1.0f64.copysign(x[i])
        };
    }
    let quotient = |v: &f64| (TANH_SMALL..TANH_ONE).contains(&v.abs()) || v.is_nan();
    if x.iter().any(quotient) {
        for i in 0..N {
            let q = tanh_quotient(x[i]);
            out[i] = if quotient(&x[i]) { q } else { out[i] };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::test_support::{lcg, ulps};

    #[test]
    fn constants() {
        assert_eq!(LOG2_E, core::f64::consts::LOG2_E);
        assert_eq!(LN2_HI + LN2_LO, core::f64::consts::LN_2);
        assert_eq!(LN2_HI.to_bits().trailing_zeros(), 21);
        assert_eq!(pow2(0.0), 1.0);
        assert_eq!(pow2(-1022.0), f64::MIN_POSITIVE);
        assert_eq!(pow2(1023.0), 2f64.powi(1023));
    }

    #[test]
    fn exp_agrees_with_libm_within_one_ulp() {
        let mut seed = 3;
        for i in 0..200_000 {
            let u = lcg(&mut seed);
            let x = match i % 3 {
                0 => 1500.0 * u - 750.0,
                1 => 20.0 * u - 10.0,
                _ => (2.0 * u - 1.0) * 1e-6,
            };
            let (e, l) = (exp(x), libm::exp(x));
            assert!(ulps(e, l) <= 1, "exp({x:e}) = {e:e}, libm {l:e}");
        }
    }

    #[test]
    fn exp_special_values() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert_eq!(exp(1.0), core::f64::consts::E);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY).to_bits(), 0.0f64.to_bits());
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(709.78), libm::exp(709.78));
        assert_eq!(exp(709.79), f64::INFINITY);
        assert_eq!(exp(1e300), f64::INFINITY);
        assert_eq!(exp(-1e300), 0.0);
        // Subnormal results, down to the smallest.
        assert_eq!(exp(-745.1), 5e-324);
        assert_eq!(exp(-745.2), 0.0);
        for x in [-708.5, -720.0, -740.0, -744.4] {
            assert!(ulps(exp(x), libm::exp(x)) <= 1, "{x}");
        }
        assert_eq!(exp(1e-300), 1.0);
    }

    #[test]
    fn tanh_agrees_with_libm_within_two_ulps() {
        let mut seed = 5;
        for i in 0..200_000 {
            let u = lcg(&mut seed);
            let x = match i % 3 {
                0 => 50.0 * u - 25.0,
                1 => 2.0 * u - 1.0,
                _ => (2.0 * u - 1.0) * 1e-5,
            };
            let (t, l) = (tanh(x), libm::tanh(x));
            assert!(ulps(t, l) <= 2, "tanh({x:e}) = {t:e}, libm {l:e}");
        }
    }

    #[test]
    fn tanh_special_values() {
        assert_eq!(tanh(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        for tiny in [5e-324, -1e-300, 1e-10, -2f64.powi(-28)] {
            assert_eq!(tanh(tiny), tiny);
        }
        assert_eq!(tanh(19.1), 1.0);
        assert_eq!(tanh(-30.0), -1.0);
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert!(tanh(f64::NAN).is_nan());
        assert!(tanh(18.0) < 1.0);
    }

    #[test]
    fn tanh_paths_agree_near_their_boundary() {
        // Both are accurate to well under an ulp, so they differ by at most one.
        let mut x = TANH_SMALL * 0.99;
        while x < TANH_SMALL * 1.01 {
            assert!(ulps(tanh_small(x), tanh_quotient(x)) <= 1, "{x}");
            x += 1e-6;
        }
        for x in [1e-300, 1e-8, 0.01, 0.3] {
            assert!(ulps(tanh_small(x), tanh_quotient(x)) <= 1, "{x}");
        }
    }

    #[test]
    fn saturated_tanh_is_the_quotient() {
        // Every double from TANH_ONE to TANH_HIGH in steps of about 2^-40 (and both ends): the
        // quotient the sign replaces is exactly 1 there, so the shortcut changes no result.
        let (lo, hi) = (TANH_ONE.to_bits(), TANH_HIGH.to_bits());
        let step = ((hi - lo) / 2_000_000).max(1);
        let mut b = lo;
        while b <= hi {
            let x = f64::from_bits(b);
            assert_eq!(tanh_quotient(x), 1.0, "{x}");
            assert_eq!(tanh_quotient(-x).to_bits(), (-1.0f64).to_bits(), "{x}");
            b += step;
        }
        assert_eq!(tanh_quotient(22.0), 1.0);
        for x in [TANH_ONE, 20.0, 22.0, 1e300, f64::INFINITY] {
            assert_eq!(tanh(x).to_bits(), tanh_quotient(x).to_bits(), "{x}");
            assert_eq!(tanh(-x).to_bits(), tanh_quotient(-x).to_bits(), "{x}");
        }
        // Just below TANH_ONE the quotient is already 1 too; the last double below 1 is
        // reached at 19.06 (55 ln(2) / 2).
        assert_eq!(tanh(f64::from_bits(TANH_ONE.to_bits() - 1)), 1.0);
        assert!(tanh(19.05) < 1.0);
    }

    #[test]
    fn lanes_are_the_scalar_functions() {
        let mut seed = 9;
        let x: [f64; 9] = core::array::from_fn(|i| match i {
            0 => -0.0,
            1 => f64::NAN,
            2 => -800.0,
            3 => 19.1,
            4 => -25.0,
            _ => 40.0 * lcg(&mut seed) - 20.0,
        });
        // No lane in the quotient's range: the small and the saturated lanes alone.
        let y = [0.1, 25.0, -30.0, -0.0];
        let ty = tanh_lanes(y);
        for i in 0..y.len() {
            assert_eq!(ty[i].to_bits(), tanh(y[i]).to_bits(), "{}", y[i]);
        }
        let e = exp_lanes(x);
        let t = tanh_lanes(x);
        for i in 0..x.len() {
            assert_eq!(e[i].to_bits(), exp(x[i]).to_bits(), "{}", x[i]);
            assert_eq!(t[i].to_bits(), tanh(x[i]).to_bits(), "{}", x[i]);
        }
    }
}
