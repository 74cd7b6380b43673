//! `sin` and `cos` together: an argument reduction, two polynomials, a quadrant swap.
//!
//! 1. Reduction, by the argument's range:
//!    - `|x| <= pi/4`: none (`k = 0`); this is the path of the Euler angles most of the time.
//!    - otherwise `k = round(x 2/pi)` (by the `1.5 2^52` shift, in the low bits of the shifted
//!      value; `k = +-1` is known without it up to `3 pi/4`) and `r = x - k pi/2` as a
//!      double-double `hi + lo` by Cody and Waite's two-piece reduction ([`PIO2_1`] exact
//!      times `k`, [`PIO2_1T`] rounded), accurate to `2^-70 |r|` unless `r` has cancelled
//!      below `2^-16 |x|`;
//!    - then (rarely: `x` within `2^-16 |x|` of a multiple of pi/2) `pi/2` in four pieces
//!      ([`PIO2_1`] .. [`PIO2_3T`], 31 + 32 + 28 + 53 bits, 156 bits of pi/2): `k` times each
//!      of the first three is exact for `|k| < 2^20`, the differences are carried exactly by
//!      [`two_sum`], so `hi + lo` is `x - k pi/2` to about `2^-100 |r|` even for the doubles
//!      closest to a multiple of pi/2;
//!    - `|x| > 2^20` (where `k` times the pieces would no longer be exact): the `libm` crate's
//!      `sincos` (Payne-Hanek reduction), as deterministic, only slower.
//!
//!    Each path gives the result the next one would (the first is the second with `k = 0`,
//!    bit for bit; the second is accurate wherever it is taken), so results are a fixed
//!    function of `x`.
//! 2. Polynomials on `|r| <= pi/4`: `sin r = r + r^3 S(r^2)` and
//!    `cos r = 1 - r^2/2 + r^4 C(r^2)`, degree 5 in `r^2` each (coefficients fitted by
//!    benches/fit_math_kernels.py), by Estrin's scheme; as in fdlibm's `__kernel_sin` and
//!    `__kernel_cos`, the `lo` part enters as `lo cos(hi)` and `-hi lo`, the small terms are
//!    summed first, and `1 - r^2/2` keeps its rounding error.
//! 3. Reconstruction: quadrant `k mod 4` swaps the two results and flips their signs.
//!
//! [`sincos_lanes`] runs the same operations in every lane when all are within pi/4, which
//! LLVM vectorises into SSE2 pairs.

use super::dd::{fast_two_sum, two_sum};

/// `2 / pi`, rounded.
const FRAC_2_PI: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883);
/// The leading 31 bits of `pi / 2`.
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
/// The next 32 bits of `pi / 2`.
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
/// The next 28 bits of `pi / 2`.
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E00_0000);
/// `pi / 2 - (PIO2_1 + PIO2_2 + PIO2_3)`, rounded.
const PIO2_3T: f64 = f64::from_bits(0x397B_839A_2520_49C1);
/// `pi / 2 - PIO2_1`, rounded.
const PIO2_1T: f64 = f64::from_bits(0x3DD0_B461_1A62_6331);
/// `2^-16`: below `2^-16 |x|`, the reduced argument has cancelled too far for the two-piece
/// reduction.
const CANCELLED: f64 = 1.0 / 65536.0;
/// `1.5 2^52`: adding it rounds a double of magnitude below `2^51` to an integer, which the
/// low bits of the sum then hold in two's complement.
pub(crate) const SHIFT: f64 = 6_755_399_441_055_744.0;
/// Up to here (below `3 pi/4`) the reduction's `k` is `+-1` for `|x| > SMALL`.
const ONE_QUADRANT: f64 = 2.35;
/// Largest `|x|` the fast reduction takes; beyond it, `libm`.
pub const FAST_LIMIT: f64 = 1_048_576.0; // 2^20

/// `S(z)` of `sin r = r + r^3 S(r^2)`, `S1 + S2 z + ... + S6 z^5`.
const S1: f64 = -0.1666666666666663;
const S2: f64 = 0.00833333333332184;
const S3: f64 = -0.00019841269829358528;
const S4: f64 = 2.755731353851415e-06;
const S5: f64 = -2.5050734389215727e-08;
const S6: f64 = 1.5895433284352438e-10;

/// `C(z)` of `cos r = 1 - r^2/2 + r^4 C(r^2)`, `C1 + C2 z + ... + C6 z^5`.
const C1: f64 = 0.041666666666666595;
const C2: f64 = -0.0013888888888873344;
const C3: f64 = 2.480158728900438e-05;
const C4: f64 = -2.755731421790987e-07;
const C5: f64 = 2.087570553679617e-09;
const C6: f64 = -1.1358757489775423e-11;

/// Largest `|x|` for which the reduction gives `k = 0` (the double just below pi/4; times
/// `2/pi` it rounds to 0.5, which rounds to the even integer 0).
const SMALL: f64 = core::f64::consts::FRAC_PI_4;

/// `x - k pi/2 = hi + lo` with `|hi| <= pi/4` (to rounding), `|lo|` at most half an ulp of
/// `hi`, and the low bits of `k`, by Cody and Waite's two-piece reduction: `x - k PIO2_1` is
/// exact, `k PIO2_1T` is rounded (an error of at most `2^-53 k 2^-34`), and Fast2Sum carries
/// the rounding of the difference. That is accurate to better than `2^-70 |r|` unless `r` has
/// cancelled to below `2^-16 |x|` (`x` near a multiple of pi/2), which [`needs_precise`]
/// detects and [`reduce_precise`] handles. `hi` is ready after two subtractions and `lo` two
/// operations later, beside the polynomials, which need it only at their end.
#[inline(always)]
fn reduce(x: f64) -> (f64, f64, u64) {
    let shifted = x * FRAC_2_PI + SHIFT;
    let k = shifted - SHIFT;
    // Exact: k PIO2_1 is, and x is within a factor 2 of it (Sterbenz) or k = 0.
    let a = x - k * PIO2_1;
    let w = k * PIO2_1T;
    let hi = a - w;
    (hi, (a - hi) - w, shifted.to_bits())
}

/// Whether the two-piece reduction of `x` gave `hi` too small for its error bound.
#[inline(always)]
fn needs_precise(x: f64, hi: f64) -> bool {
    hi.abs() < x.abs() * CANCELLED
}

/// [`reduce`] with `pi/2` in four pieces (31 + 32 + 28 + 53 bits, 156 bits of pi/2): `k`
/// times each of the first three is exact for `|k| < 2^20`, the differences are carried
/// exactly by [`two_sum`], so `hi + lo` is `x - k pi/2` to about `2^-100 |r|` even for the
/// doubles closest to a multiple of pi/2.
#[cold]
#[inline(never)]
fn reduce_precise(x: f64) -> (f64, f64, u64) {
    let shifted = x * FRAC_2_PI + SHIFT;
    let k = shifted - SHIFT;
    let a = x - k * PIO2_1;
    let (r1, e1) = two_sum(a, -(k * PIO2_2));
    let (r2, e2) = two_sum(r1, -(k * PIO2_3));
    let (hi, lo) = fast_two_sum(r2, (e1 + e2) - k * PIO2_3T);
    (hi, lo, shifted.to_bits())
}

/// `sin(hi + lo)` for `|hi| <= pi/4`, `|lo|` about an ulp of `hi` at most:
/// `hi + (v S1 + (v z R(z) + lo (1 - z/2)))` with `z = hi^2`, `v = z hi` and
/// `S(z) = S1 + z R(z)`: as in fdlibm's `__kernel_sin`, the largest correction `v S1` is one
/// rounding and the smaller terms are summed first; `R` by Estrin's scheme, so that the
/// dependency chain from `hi` is 10 operations.
#[inline(always)]
fn sin_kernel(hi: f64, lo: f64) -> f64 {
    let z = hi * hi;
    let z2 = z * z;
    let z4 = z2 * z2;
    let r = ((S2 + S3 * z) + z2 * (S4 + S5 * z)) + z4 * S6;
    let v = z * hi;
    hi + (((v * z) * r + (lo - (0.5 * z) * lo)) + v * S1)
}

/// `cos(hi + lo)` for `|hi| <= pi/4`, `|lo|` about an ulp of `hi` at most:
/// `w + (((1 - w) - z/2) + (z^2 C(z) - hi lo))` with `w = 1 - z/2` rounded and its rounding
/// error recovered exactly; `z^2 C(z)` as three products with `z^2`, `z^4`, `z^6`, which keeps
/// the chain from `hi` to 9 operations.
#[inline(always)]
fn cos_kernel(hi: f64, lo: f64) -> f64 {
    let z = hi * hi;
    let z2 = z * z;
    let z4 = z2 * z2;
    let tail = (z2 * (C1 + C2 * z) + z4 * (C3 + C4 * z)) + (z4 * z2) * (C5 + C6 * z);
    let half_z = 0.5 * z;
    let w = 1.0 - half_z;
    w + (((1.0 - w) - half_z) + (tail - hi * lo))
}

/// `(sin x, cos x)` for `|x| <= SMALL`: the kernels alone. The reduction gives `k = 0`,
/// `hi = x`, `lo = +0` there, so this is bit-identical to the kernels after [`reduce`].
#[inline(always)]
fn sincos_small(x: f64) -> (f64, f64) {
    let s = sin_kernel(x, 0.0);
    // sin(-0) = -0 (the kernel's sums give +0).
    (if x == 0.0 { x } else { s }, cos_kernel(x, 0.0))
}

/// `(sin x, cos x)` from the reduced argument `hi + lo` and the low bits of `k`.
#[inline(always)]
fn sincos_quadrant(hi: f64, lo: f64, k: u64) -> (f64, f64) {
    let s = sin_kernel(hi, lo);
    let c = cos_kernel(hi, lo);
    // Quadrant k mod 4: (s, c), (c, -s), (-s, -c), (-c, s).
    let (s, c) = if k & 1 == 0 { (s, c) } else { (c, -s) };
    if k & 2 == 0 {
        (s, c)
    } else {
        (-s, -c)
    }
}

/// `(sin x, cos x)` for `|x| <= FAST_LIMIT` through [`reduce_precise`].
#[cold]
#[inline(never)]
fn sincos_precise(x: f64) -> (f64, f64) {
    let (hi, lo, k) = reduce_precise(x);
    sincos_quadrant(hi, lo, k)
}

/// `(sin x, cos x)` for `SMALL < |x| <= FAST_LIMIT`. Up to `3 pi/4` (a yaw angle, say)
/// `k = +-1` is known without computing it, which shortens the path by three operations;
/// the result is that of [`reduce`] with `k = +-1` bit for bit (the kernels are exactly odd
/// and even in `hi + lo`).
#[inline(always)]
fn sincos_medium(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax <= ONE_QUADRANT {
        let a = ax - PIO2_1;
        let hi = a - PIO2_1T;
        if needs_precise(ax, hi) {
            return sincos_precise(x);
        }
        let lo = (a - hi) - PIO2_1T;
        // sin(|x|) = cos r, cos(|x|) = -sin r.
        return (cos_kernel(hi, lo).copysign(x), -sin_kernel(hi, lo));
    }
    let (hi, lo, k) = reduce(x);
    if needs_precise(x, hi) {
        return sincos_precise(x);
    }
    sincos_quadrant(hi, lo, k)
}

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sincos(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax <= SMALL {
        sincos_small(x)
    } else if ax <= FAST_LIMIT {
        sincos_medium(x)
    } else {
        libm::sincos(x)
    }
}

/// `sin x`, bit-identical to `sincos(x).0`, computing only the polynomial it needs.
#[inline]
pub fn sin(x: f64) -> f64 {
    let ax = x.abs();
    if ax <= SMALL {
        return sincos_small(x).0;
    }
    if ax > FAST_LIMIT {
        return libm::sincos(x).0;
    }
    let (hi, lo, k) = reduce(x);
    if needs_precise(x, hi) {
        return sincos_precise(x).0;
    }
    let v = if k & 1 == 0 {
        sin_kernel(hi, lo)
    } else {
        cos_kernel(hi, lo)
    };
    if k & 2 == 0 {
        v
    } else {
        -v
    }
}

/// `cos x`, bit-identical to `sincos(x).1`, computing only the polynomial it needs.
#[inline]
pub fn cos(x: f64) -> f64 {
    let ax = x.abs();
    if ax <= SMALL {
        return cos_kernel(x, 0.0);
    }
    if ax > FAST_LIMIT {
        return libm::sincos(x).1;
    }
    let (hi, lo, k) = reduce(x);
    if needs_precise(x, hi) {
        return sincos_precise(x).1;
    }
    let v = if k & 1 == 0 {
        cos_kernel(hi, lo)
    } else {
        sin_kernel(hi, lo)
    };
    if (k + 1) & 2 == 0 {
        v
    } else {
        -v
    }
}

/// `(sin x_i, cos x_i)` for every lane, bit-identical to [`sincos`] lane by lane. When every
/// lane is within pi/4 (the Euler angles, most of the time) the lanes run the same
/// operations, which LLVM vectorises (use an even `N`: SSE2 holds two doubles); otherwise each
/// lane takes its own path.
#[inline(always)]
pub fn sincos_lanes<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    if x.iter().all(|v| v.abs() <= SMALL) {
        for i in 0..N {
            (s[i], c[i]) = sincos_small(x[i]);
        }
        return (s, c);
    }
    for i in 0..N {
        (s[i], c[i]) = sincos(x[i]);
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::test_support::{lcg, ulps};

    #[test]
    fn pieces_of_pi_over_2_are_exact_multiples_and_add_up() {
        // Each piece has at most 32 significant bits, so k * piece is exact for |k| < 2^20.
        for (piece, bits) in [(PIO2_1, 31), (PIO2_2, 32), (PIO2_3, 28)] {
            let trailing = piece.to_bits().trailing_zeros();
            assert_eq!(53 - trailing, bits, "{piece:e}");
        }
        // Their sum is pi/2 (the double nearest to it, and the remainder is what is left).
        assert_eq!(PIO2_1 + PIO2_2, core::f64::consts::FRAC_PI_2);
        assert_eq!(PIO2_1 + PIO2_1T, core::f64::consts::FRAC_PI_2);
        assert_eq!(PIO2_2 + (PIO2_3 + PIO2_3T), PIO2_1T);
        assert!(PIO2_3 < 2f64.powi(-64) && PIO2_3T < 2f64.powi(-100));
    }

    #[test]
    fn agrees_with_libm_within_one_ulp() {
        let mut seed = 1;
        for i in 0..200_000 {
            let u = lcg(&mut seed);
            let x = match i % 4 {
                0 => 8.0 * u - 4.0,
                1 => 200.0 * u - 100.0,
                2 => (2.0 * u - 1.0) * FAST_LIMIT,
                _ => (2.0 * u - 1.0) * 1e-3,
            };
            let (s, c) = sincos(x);
            let (ls, lc) = libm::sincos(x);
            assert!(
                ulps(s, ls) <= 1 && ulps(c, lc) <= 1,
                "x = {x:e}: {s:e} {c:e} vs {ls:e} {lc:e}"
            );
        }
    }

    #[test]
    fn special_values() {
        assert_eq!(sincos(0.0).0.to_bits(), 0.0f64.to_bits());
        assert_eq!(sincos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(sincos(0.0).1, 1.0);
        assert_eq!(sincos(-0.0).1, 1.0);
        for tiny in [1e-300, -5e-324, 2f64.powi(-30), -1e-10] {
            assert_eq!(sincos(tiny), (tiny, 1.0), "{tiny:e}");
        }
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sincos(bad);
            assert!(s.is_nan() && c.is_nan());
        }
        // Past the fast limit, libm itself.
        for huge in [FAST_LIMIT * 1.0000001, 1e9, -3e15, 1e300, f64::MAX] {
            assert_eq!(sincos(huge), libm::sincos(huge));
        }
        // At multiples of pi/2 the small result keeps its relative accuracy.
        let (s, c) = sincos(core::f64::consts::PI);
        assert_eq!(s, libm::sin(core::f64::consts::PI));
        assert_eq!(c, -1.0);
    }

    #[test]
    fn the_paths_agree_where_they_meet() {
        // The small-argument path is the reduction with k = 0; sin and cos alone are the
        // halves of sincos.
        let mut seed = 3;
        for i in 0..100_000 {
            let x = match i % 3 {
                0 => (2.0 * lcg(&mut seed) - 1.0) * SMALL,
                1 => (2.0 * lcg(&mut seed) - 1.0) * 10.0,
                _ => (2.0 * lcg(&mut seed) - 1.0) * 2.0 * FAST_LIMIT,
            };
            let (s, c) = sincos(x);
            if x.abs() <= SMALL && x != 0.0 {
                let (hi, lo, k) = reduce(x);
                let (rs, rc) = sincos_quadrant(hi, lo, k);
                assert_eq!(
                    (s.to_bits(), c.to_bits()),
                    (rs.to_bits(), rc.to_bits()),
                    "{x}"
                );
            }
            assert_eq!(
                (sin(x).to_bits(), cos(x).to_bits()),
                (s.to_bits(), c.to_bits()),
                "{x}"
            );
        }
        assert_eq!(reduce(SMALL).2 & 3, 0);
        assert_eq!(reduce(f64::from_bits(SMALL.to_bits() + 1)).2 & 3, 1);
        assert_eq!(reduce(-f64::from_bits(SMALL.to_bits() + 1)).2 & 3, 3);
        assert_eq!(reduce(ONE_QUADRANT).2 & 3, 1);
        assert_eq!(reduce(-ONE_QUADRANT).2 & 3, 3);
        // The one-quadrant shortcut is the general reduction with k = +-1.
        for i in 0..20_000 {
            let x = SMALL + (ONE_QUADRANT - SMALL) * (i as f64 / 19_999.0);
            for x in [x, -x] {
                let (hi, lo, k) = reduce(x);
                let general = if needs_precise(x, hi) {
                    sincos_precise(x)
                } else {
                    sincos_quadrant(hi, lo, k)
                };
                let (s, c) = sincos(x);
                assert_eq!(
                    (s.to_bits(), c.to_bits()),
                    (general.0.to_bits(), general.1.to_bits()),
                    "{x}"
                );
            }
        }
        // Near multiples of pi/2 the precise reduction takes over; where both are accurate
        // they agree to an ulp.
        for k in 1..2000 {
            let m = k as f64 * core::f64::consts::FRAC_PI_2;
            for x in [
                m,
                f64::from_bits(m.to_bits() + 1),
                m * (1.0 + 1e-6),
                m * (1.0 + 3e-5),
            ] {
                let (hi, lo, bits) = reduce(x);
                let precise = sincos_precise(x);
                let quick = sincos_quadrant(hi, lo, bits);
                let expected = if needs_precise(x, hi) { precise } else { quick };
                assert_eq!(sincos(x), expected, "{x}");
                if !needs_precise(x, hi) {
                    assert!(
                        ulps(quick.0, precise.0) <= 1 && ulps(quick.1, precise.1) <= 1,
                        "{x}"
                    );
                }
            }
        }
    }

    #[test]
    fn lanes_are_the_scalar_function() {
        let mut seed = 7;
        let x: [f64; 11] = core::array::from_fn(|i| match i {
            0 => -0.0,
            1 => f64::NAN,
            2 => 3e7,
            3 => f64::INFINITY,
            _ => 40.0 * lcg(&mut seed) - 20.0,
        });
        let (s, c) = sincos_lanes(x);
        for i in 0..x.len() {
            let (es, ec) = sincos(x[i]);
            assert_eq!(
                (s[i].to_bits(), c[i].to_bits()),
                (es.to_bits(), ec.to_bits()),
                "{}",
                x[i]
            );
        }
        let small = [0.1, -0.7, 0.0, SMALL];
        let (s, c) = sincos_lanes(small);
        for i in 0..small.len() {
            assert_eq!((s[i], c[i]), sincos(small[i]));
        }
    }
}
