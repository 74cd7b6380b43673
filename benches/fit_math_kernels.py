"""Fit the polynomial coefficients of the core's math kernels (rust/quadctl-core/src/math/).

    python3 benches/fit_math_kernels.py          # about a minute; prints the Rust constants

A one-off generator, kept so that the constants in the kernels can be re-derived: each kernel
evaluates ``f(x) ~ lead(x) + scale(x) * P(w(x))`` for a polynomial ``P`` whose coefficients this
script finds by the Remez exchange algorithm in mpmath at 200 bits, minimising the largest
weighted error ``|weight(w) (g(w) - P(w))|`` over the kernel's reduced interval, where the weight
turns an error in ``P`` into the relative error it causes in the kernel's result. The
coefficients are then rounded to doubles (the lowest-order one first, refitting the others each
time, so that each rounding is compensated by the rest), and the error of the rounded
polynomial is reported, also as a fraction of an ulp of the result (``2^-53`` relative).

The reduced intervals (the argument reductions in the kernels produce them):

- ``sin``: ``sin x = x + x^3 S(x^2)`` for ``|x| <= pi/4``;
- ``cos``: ``cos x = 1 - x^2/2 + x^4 C(x^2)`` for ``|x| <= pi/4``;
- ``exp`` and ``expm1``: ``e^r = 1 + r + r^2 E(r)`` for ``|r| <= ln(2)/2``, weighted by the
  relative error of ``expm1`` (the stricter of the two);
- ``tanh`` (small arguments): ``tanh x = x + x^3 T(x^2)`` for ``|x| < 1/2``;
- ``asin``: ``asin(s) = s + s w A(w)`` with ``w = s^2`` for ``0 <= s <= 1/2``.
"""

from __future__ import annotations

import mpmath as mp

mp.mp.prec = 200


def remez(g, weight, lo, hi, degree, iterations=30, grid=4000):
    """Minimax coefficients ``c[0..degree]`` of ``sum c_i w^i ~ g(w)`` on ``[lo, hi]`` under ``weight``."""
    n = degree + 1
    lo, hi = mp.mpf(lo), mp.mpf(hi)
    # Start from the Chebyshev extrema.
    nodes = [(lo + hi) / 2 - (hi - lo) / 2 * mp.cos(mp.pi * (j + mp.mpf(1) / 3) / (n + 1)) for j in range(n + 1)]
    # Midpoints of a uniform grid: never exactly on a removable singularity such as w = 0.
    xs = [lo + (hi - lo) * (j + mp.mpf(1) / 2) / grid for j in range(grid)]
    gx = [g(x) for x in xs]
    wx = [weight(x) for x in xs]
    coeffs = None
    for _ in range(iterations):
        a = mp.matrix(n + 1, n + 1)
        b = mp.matrix(n + 1, 1)
        for j, x in enumerate(nodes):
            for i in range(n):
                a[j, i] = x**i
            a[j, n] = (-1) ** j / weight(x)
            b[j] = g(x)
        sol = mp.lu_solve(a, b)
        coeffs = [sol[i] for i in range(n)]
        err = [wx[k] * (gx[k] - mp.polyval(coeffs[::-1], xs[k])) for k in range(len(xs))]
        # One extremum per run of equal sign, then the n + 1 largest alternating ones.
        ext = []
        k = 0
        while k < len(err):
            m = k
            while k < len(err) and mp.sign(err[k]) == mp.sign(err[m]):
                if abs(err[k]) > abs(err[m]):
                    m = k
                k += 1
            ext.append(m)
        while len(ext) > n + 1:
            # Drop the smaller end, keeping the alternation.
            if abs(err[ext[0]]) < abs(err[ext[-1]]):
                ext.pop(0)
            else:
                ext.pop()
        if len(ext) < n + 1:
            break
        new_nodes = [xs[m] for m in ext]
        if all(abs(u - v) < (hi - lo) / grid / 2 for u, v in zip(new_nodes, nodes, strict=True)):
            break
        nodes = new_nodes
    return coeffs


def max_error(g, weight, lo, hi, coeffs, grid=20000):
    lo, hi = mp.mpf(lo), mp.mpf(hi)
    worst = mp.mpf(0)
    for j in range(grid):
        x = lo + (hi - lo) * (j + mp.mpf(1) / 2) / grid
        worst = max(worst, abs(weight(x) * (g(x) - mp.polyval(coeffs[::-1], x))))
    return worst


def rounded_fit(g, weight, lo, hi, degree, fixed=()):
    """Remez fit with the coefficients rounded to doubles one at a time (lowest order first),
    refitting the remaining ones to the residual each time. ``fixed`` are leading coefficients
    given exactly (as doubles) and not fitted."""
    fixed = [float(c) for c in fixed]
    while len(fixed) <= degree:
        k = len(fixed)

        def residual(w, k=k):
            return (g(w) - mp.polyval([mp.mpf(c) for c in fixed][::-1], w)) / w**k

        def res_weight(w, k=k):
            return weight(w) * w**k

        rest = remez(residual, res_weight, lo, hi, degree - k)
        fixed.append(float(rest[0]))
    return fixed


def report(name, g, weight, lo, hi, degree, fixed=()):
    coeffs = rounded_fit(g, weight, lo, hi, degree, fixed)
    err = max_error(g, weight, lo, hi, [mp.mpf(c) for c in coeffs])
    print(f"// {name}: degree {degree}, max weighted error {mp.nstr(err, 3)} = {mp.nstr(err * 2**53, 3)} ulp")
    for i, c in enumerate(coeffs):
        print(f"    {c!r:>26}, // {name} {i}")
    return coeffs


def sin_s(z):
    x = mp.sqrt(z)
    return (mp.sin(x) - x) / (x * z)


def cos_c(z):
    x = mp.sqrt(z)
    return (mp.cos(x) - 1 + z / 2) / (z * z)


def exp_e(r):
    return (mp.exp(r) - 1 - r) / (r * r)


def tanh_t(z):
    x = mp.sqrt(z)
    return (mp.tanh(x) / x - 1) / z


def asin_a(w):
    s = mp.sqrt(w)
    return (mp.asin(s) / s - 1) / w


def main():
    pio4sq = (mp.pi / 4) ** 2
    # Relative error of the result caused by an error in P.
    report("sin", sin_s, lambda z: z * mp.sqrt(z) / mp.sin(mp.sqrt(z)), 0, pio4sq, 5)
    report("cos", cos_c, lambda z: z * z / mp.cos(mp.sqrt(z)), 0, pio4sq, 5)
    half_ln2 = mp.log(2) / 2
    # expm1 is the stricter: r^2 / |e^r - 1| >= r^2 / e^r on this interval.
    report("exp", exp_e, lambda r: r * r / abs(mp.expm1(r)), -half_ln2, half_ln2, 11)
    report("tanh", tanh_t, lambda z: z, 0, mp.mpf(1) / 4, 9)
    report("asin", asin_a, lambda w: w, 0, mp.mpf(1) / 4, 12)


if __name__ == "__main__":
    main()
