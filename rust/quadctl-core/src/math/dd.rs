//! Error-free transformations in plain IEEE-754 double arithmetic: the exact rounding error of
//! a sum or a product as a second double (no fused multiply-add, so every target computes the
//! same bits). The kernels use them to carry a value to about 106 bits where one rounding
//! would cost too much of the result's last bit.

/// `(s, e)` with `s = fl(a + b)` and `s + e = a + b` exactly, for any `a`, `b` (Knuth's
/// TwoSum, 6 operations).
#[inline(always)]
pub(crate) fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// [`two_sum`] when `a == 0` or the exponent of `a` is at least that of `b` (Dekker's
/// Fast2Sum, 3 operations).
#[inline(always)]
pub(crate) fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

/// Veltkamp's split `a = hi + lo`, `hi` with 26 significant bits and `lo` with 27.
#[inline(always)]
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2^27 + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// `(p, e)` with `p = fl(a b)` and `p + e = a b` exactly (Dekker's product, 17 operations),
/// for `a`, `b` and `a b` far enough from overflow (`2^27 |a|` finite) and underflow.
#[inline(always)]
pub(crate) fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `v = m 2^e` with an integer significand `m`.
    fn decompose(v: f64) -> (i128, i32) {
        let bits = v.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as i32;
        let frac = (bits & ((1 << 52) - 1)) as i128;
        let (m, e) = if biased == 0 {
            (frac, -1074)
        } else {
            (frac | (1 << 52), biased - 1075)
        };
        (if v < 0.0 { -m } else { m }, e)
    }

    /// `sum(plus) - sum(minus)` exactly, as an integer multiple of the smallest exponent's
    /// power of two (the values here span less than 120 bits).
    fn exact_difference(plus: &[f64], minus: &[f64]) -> i128 {
        let parts: Vec<(i128, i32)> = plus
            .iter()
            .map(|&v| decompose(v))
            .chain(minus.iter().map(|&v| {
                let (m, e) = decompose(v);
                (-m, e)
            }))
            .filter(|&(m, _)| m != 0)
            .collect();
        let base = parts.iter().map(|&(_, e)| e).min().unwrap_or(0);
        parts.iter().map(|&(m, e)| m << (e - base)).sum()
    }

    #[test]
    fn sums_are_exact() {
        let cases = [
            (1.0, 1e-17),
            (1e-17, 1.0),
            (0.1, 0.2),
            (-0.3, 0.1),
            (3.0, -3.0),
            (0.0, 1e-20),
            (1.5, 2f64.powi(-60)),
            (-2.5e-8, 7.0 / 3.0),
        ];
        for (a, b) in cases {
            let (s, e) = two_sum(a, b);
            assert_eq!(s, a + b);
            assert_eq!(exact_difference(&[a, b], &[s, e]), 0, "two_sum({a}, {b})");
            if a == 0.0 || a.abs() >= b.abs() {
                assert_eq!(fast_two_sum(a, b), (s, e), "fast_two_sum({a}, {b})");
            }
        }
    }

    #[test]
    fn products_are_exact() {
        let cases = [
            (0.1, 0.3),
            (1.0 / 3.0, 3.0),
            (-core::f64::consts::E, core::f64::consts::SQRT_2),
            (123456.789, 1e-3),
            (1.0 / 3.0, -1.0 / 7.0),
        ];
        for (a, b) in cases {
            let (p, e) = two_prod(a, b);
            assert_eq!(p, a * b);
            let ((ma, ea), (mb, eb)) = (decompose(a), decompose(b));
            let exact = (ma * mb, ea + eb);
            let ((mp, ep), (me, ee)) = (decompose(p), decompose(e));
            let base = exact.1.min(ep).min(ee);
            let residual =
                (exact.0 << (exact.1 - base)) - (mp << (ep - base)) - (me << (ee - base));
            assert_eq!(residual, 0, "two_prod({a}, {b})");
        }
    }
}
