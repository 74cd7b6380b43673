//! `sin(x + d)` and `cos(x + d)` from `sin x`, `cos x` and a small step `d`, by the angle
//! addition formulas: what an RK4 stage needs of its angles (`x` the angle at the start of
//! the step, `d = h/2 k` or `h k` the stage's increment) and of its time (`x = t`,
//! `d = h/2` or `h`), without a second full [`sincos`].
//!
//! For `|d| <= SHIFT_LIMIT` (`2^-6`) the step's own sine and versine come from short Taylor
//! polynomials, `sin d = d + d^3 (-1/6 + d^2 (1/120 - d^2/5040))` and
//! `1 - cos d = d^2/2 - d^4 (1/24 - d^2/720)`, whose truncation errors (`d^9/9!` relative to
//! `d`, `d^8/8!` absolute) stay below `2^-64` of the result there, and
//!
//! ```text
//! sin(x + d) = sin x + (cos x sin d - sin x (1 - cos d))
//! cos(x + d) = cos x - (sin x sin d + cos x (1 - cos d))
//! ```
//!
//! where the leading term passes exactly and only the corrections (of size `|d|`) are rounded:
//! the result is the sum of `sin x`'s own error (below 0.76 ulp) and about one rounding of the
//! result (2 ulps at most, tested). For a larger `d` it is [`sincos`] of `x + d`, rounded
//! (which adds the error of rounding the sum, half an ulp of `x`). The branch is on `d` alone, so
//! every result is a fixed function of `(x, sin x, cos x, d)`: the same bits on every target.

use super::sincos;

/// Largest `|d|` the polynomials take (`2^-6`); beyond it, [`sincos`] of `x + d`.
pub const SHIFT_LIMIT: f64 = 0.015625;

/// `-1/3!`, `1/5!`, `-1/7!` (sine) and `1/4!`, `1/6!` (versine), rounded.
const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5040.0;
const V4: f64 = 1.0 / 24.0;
const V6: f64 = 1.0 / 720.0;

/// `(sin d, 1 - cos d)` for `|d| <= SHIFT_LIMIT`.
#[inline(always)]
fn sin_versine_small(d: f64) -> (f64, f64) {
    let z = d * d;
    let sin_d = d + (d * z) * (S3 + z * (S5 + z * S7));
    let versine = 0.5 * z - (z * z) * (V4 - z * V6);
    (sin_d, versine)
}

/// `(sin(x_i + d_i), cos(x_i + d_i))` for every lane, given `s_i = sin x_i` and
/// `c_i = cos x_i` (as [`sincos`] computed them). When every `|d_i| <= SHIFT_LIMIT` the lanes
/// run the same operations, which LLVM vectorises; otherwise each lane takes its own path.
/// Each lane is bit-identical to the one-lane call.
#[inline(always)]
pub fn sincos_shifted<const N: usize>(
    x: [f64; N],
    s: [f64; N],
    c: [f64; N],
    d: [f64; N],
) -> ([f64; N], [f64; N]) {
    let mut sin_out = [0.0; N];
    let mut cos_out = [0.0; N];
    if d.iter().all(|v| v.abs() <= SHIFT_LIMIT) {
        for i in 0..N {
            (sin_out[i], cos_out[i]) = shift_small(s[i], c[i], d[i]);
        }
        return (sin_out, cos_out);
    }
    for i in 0..N {
        (sin_out[i], cos_out[i]) = if d[i].abs() <= SHIFT_LIMIT {
            shift_small(s[i], c[i], d[i])
        } else {
            sincos(x[i] + d[i])
        };
    }
    (sin_out, cos_out)
}

/// The addition formulas for `|d| <= SHIFT_LIMIT`.
#[inline(always)]
fn shift_small(s: f64, c: f64, d: f64) -> (f64, f64) {
    let (sd, vd) = sin_versine_small(d);
    (s + (c * sd - s * vd), c - (s * sd + c * vd))
}

#[cfg(test)]
mod tests {
    use super::super::dd::two_sum;
    use super::*;
    use crate::math::test_support::{lcg, ulps};

    /// `sin(x + d)`, `cos(x + d)` of the exact sum, to well under an ulp: the kernel at the
    /// rounded sum `a` plus the first-order correction for the sum's rounding error `e`.
    fn exact(x: f64, d: f64) -> (f64, f64) {
        let (a, e) = two_sum(x, d);
        let (s, c) = sincos(a);
        (s + c * e, c - s * e)
    }

    /// The error of `got` against `want` in ulps of `scale`, the largest of the terms the
    /// addition formula adds and the result (`sin x`, `cos x sin d`, `sin(x + d)` for the
    /// sine): where `sin(x + d)` cancels to almost nothing, its error is that of the terms,
    /// absolute, not relative.
    fn err_ulps(got: f64, want: f64, scale: f64) -> f64 {
        let ulp = f64::from_bits(scale.abs().to_bits() + 1) - scale.abs();
        (got - want).abs() / ulp
    }

    #[test]
    fn the_polynomials_are_sine_and_versine() {
        // Against the full kernel at the largest and smaller steps: the truncation is far
        // below an ulp, so any difference is the kernel's own rounding (one ulp at most).
        let mut seed = 11;
        for _ in 0..100_000 {
            let d = (2.0 * lcg(&mut seed) - 1.0) * SHIFT_LIMIT;
            let (sd, vd) = sin_versine_small(d);
            let (s, c) = sincos(d);
            assert!(ulps(sd, s) <= 1, "{d:e}");
            // 1 - cos d from the kernel cancels; compare absolutely, to an ulp of 1.
            assert!(((1.0 - vd) - c).abs() <= f64::EPSILON, "{d:e}");
        }
        assert_eq!(sin_versine_small(0.0), (0.0, 0.0));
    }

    #[test]
    fn shifted_sines_are_the_sines_of_the_sum_to_two_ulps() {
        let mut seed = 5;
        let mut worst = (0.0f64, 0.0f64);
        for i in 0..400_000 {
            let x = match i % 3 {
                0 => (2.0 * lcg(&mut seed) - 1.0) * 1.5,  // roll, pitch
                1 => (2.0 * lcg(&mut seed) - 1.0) * 40.0, // yaw, time
                _ => (2.0 * lcg(&mut seed) - 1.0) * 0.02,
            };
            // Steps of every size up to the limit (beyond it, the kernel at the rounded sum).
            let d = (2.0 * lcg(&mut seed) - 1.0) * SHIFT_LIMIT * [1e-6, 1e-2, 1.0, 1.0][i % 4];
            let (s, c) = sincos(x);
            let ([gs], [gc]) = sincos_shifted([x], [s], [c], [d]);
            let (ws, wc) = exact(x, d);
            let es = err_ulps(gs, ws, s.abs().max(ws.abs()).max((c * d).abs()));
            let ec = err_ulps(gc, wc, c.abs().max(wc.abs()).max((s * d).abs()));
            worst = (worst.0.max(es), worst.1.max(ec));
            assert!(
                es <= 2.0 && ec <= 2.0,
                "x = {x:e}, d = {d:e}: {es} {ec} ulps"
            );
        }
        // The bound is not slack: some arguments come near an ulp.
        assert!(worst.0 > 0.5 && worst.1 > 0.5, "{worst:?}");
    }

    #[test]
    fn lanes_are_the_one_lane_call_and_large_steps_take_the_kernel() {
        let mut seed = 9;
        for i in 0..10_000 {
            let x: [f64; 3] = core::array::from_fn(|_| (2.0 * lcg(&mut seed) - 1.0) * 3.0);
            // Every few calls one lane has a step past the limit.
            let d: [f64; 3] = core::array::from_fn(|j| {
                let big = i % 5 == 0 && j == i % 3;
                (2.0 * lcg(&mut seed) - 1.0) * SHIFT_LIMIT * if big { 3.0 } else { 1.0 }
            });
            let sc = x.map(sincos);
            let (s, c) = (sc.map(|v| v.0), sc.map(|v| v.1));
            let (ls, lc) = sincos_shifted(x, s, c, d);
            for j in 0..3 {
                let ([es], [ec]) = sincos_shifted([x[j]], [s[j]], [c[j]], [d[j]]);
                assert_eq!(
                    (ls[j].to_bits(), lc[j].to_bits()),
                    (es.to_bits(), ec.to_bits())
                );
                if d[j].abs() > SHIFT_LIMIT {
                    assert_eq!((es, ec), sincos(x[j] + d[j]));
                }
            }
        }
        // A zero step gives the angle's own sine and cosine back.
        let (s, c) = sincos(0.7);
        assert_eq!(sincos_shifted([0.7], [s], [c], [0.0]), ([s], [c]));
    }
}
