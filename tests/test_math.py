"""Accuracy of the core's math kernels (rust/quadctl-core/src/math/), in ulps of the exact result.

Each kernel is evaluated by the core over numpy arrays (``quadctl._core.math_kernel``): at least
10^6 arguments per function across the domain the model uses and beyond, plus the edge cases
(0, -0, subnormals, huge, inf, NaN, the arcsin bounds, the doubles nearest to multiples of pi/2).

The exact values come from two sources. For the bulk, x86-64 extended precision (numpy's
``longdouble``: the C library's ``sinl``, ``expl``, ... with a 64-bit significand, 11 bits more
than a double), which is vectorised; it is itself checked against mpmath at 120 bits on a sample
of every set, and must be within ``2^-61`` (relative) of it, so it measures errors to about
0.001 ulp. The arguments where extended precision is weakest, the doubles nearest to multiples of
pi/2 (where sin or cos nearly vanishes), are measured against mpmath directly. The whole file runs
in a few seconds.

``MAX_ULPS`` are the bounds stated in docs/performance.md; the measured maxima are printed with
``pytest -s``.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from quadctl import _core

MAX_ULPS = {"sin": 0.76, "cos": 0.76, "exp": 0.75, "tanh": 0.75, "asin": 0.66}
"""Largest error allowed (and stated), in ulps of the exact result."""

MPMATH_BITS = 120
LONG_DOUBLE_OK = np.finfo(np.longdouble).nmant >= 63

pytestmark = pytest.mark.skipif(
    not LONG_DOUBLE_OK, reason="needs x86 extended precision (80-bit long double) for the bulk reference"
)

EXACT = {
    "sin": np.sin,
    "cos": np.cos,
    "exp": np.exp,
    "tanh": np.tanh,
    "asin": np.arcsin,
}
MP = {"sin": mpmath.sin, "cos": mpmath.cos, "exp": mpmath.exp, "tanh": mpmath.tanh, "asin": mpmath.asin}


def _log_uniform(rng: np.random.Generator, lo: float, hi: float, n: int) -> np.ndarray:
    """``n`` values with ``log2 |x|`` uniform in ``[lo, hi]`` and random signs."""
    mags = np.exp2(rng.uniform(lo, hi, n))
    return np.where(rng.random(n) < 0.5, -mags, mags)


def _specials(*values: float) -> np.ndarray:
    base = np.array(values + (0.0, -0.0, 5e-324, -5e-324, 1e-300, -1e-300, 2.0**-30, -(2.0**-30), 1e-8), dtype=float)
    with np.errstate(over="ignore"):  # the neighbour of the largest double is infinity
        return np.concatenate([base, np.nextafter(base, np.inf), np.nextafter(base, -np.inf)])


def _pi_half_multiples(kmax: int) -> np.ndarray:
    """The doubles nearest to ``k pi/2`` for ``k = 1..kmax`` and their neighbours, both signs."""
    mpmath.mp.prec = MPMATH_BITS
    near = np.array([float(mpmath.mpf(k) * mpmath.pi / 2) for k in range(1, kmax + 1)])
    x = np.concatenate([near, np.nextafter(near, np.inf), np.nextafter(near, 0.0)])
    return np.concatenate([x, -x])


def arguments(name: str) -> np.ndarray:
    """The deterministic test set of ``name``: at least 10^6 arguments and the edge cases."""
    rng = np.random.default_rng({"sin": 1, "cos": 2, "exp": 3, "tanh": 4, "asin": 5}[name])
    if name in ("sin", "cos"):
        parts = [
            rng.uniform(-math.pi / 4, math.pi / 4, 400_000),  # Euler angles: no reduction
            rng.uniform(-10.0, 10.0, 300_000),  # angles, trajectory phases
            _log_uniform(rng, -30, 20, 200_000),  # every magnitude of the fast path
            rng.uniform(0.0, 2.0**20, 100_000),  # long times (sin t)
            _log_uniform(rng, 20, 1000, 20_000),  # beyond 2^20 (libm's reduction)
            _specials(math.pi / 4, 2.0**20, 1e22, 1e300, 1.7976931348623157e308),
        ]
    elif name == "exp":
        parts = [
            rng.uniform(-746.0, 710.0, 500_000),  # the whole range, subnormal results included
            rng.uniform(-10.0, 1.0, 300_000),  # the RBF layer's exponents
            _log_uniform(rng, -60, 0, 200_000),  # near 0
            rng.uniform(-745.2, -708.0, 20_000),  # subnormal results
            _specials(709.78, 709.79, -745.13, -745.14, -708.4, 1.0, -1.0, 800.0, -800.0, 1e300, -1e300),
        ]
    elif name == "tanh":
        parts = [
            rng.uniform(-0.5, 0.5, 400_000),  # the polynomial (the sigmoids' usual range)
            rng.uniform(-25.0, 25.0, 300_000),  # the quotient, up to where tanh rounds to 1
            _log_uniform(rng, -40, 5, 300_000),  # every magnitude
            _specials(0.5, -0.5, 19.0, 19.1, 22.0, 30.0, 1e300),
        ]
    else:
        parts = [
            rng.uniform(-1.0, 1.0, 500_000),
            1.0 - np.abs(_log_uniform(rng, -53, -1, 300_000)),  # towards +-1
            np.abs(_log_uniform(rng, -53, -1, 100_000)) - 1.0,
            _log_uniform(rng, -40, -1, 200_000),  # near 0
            _specials(0.5, -0.5, 1.0, -1.0, 0.9999999999999999, -0.9999999999999999, 0.25),
        ]
    return np.concatenate(parts)


def ulp_errors(computed: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """``|computed - exact|`` in ulps of ``exact`` (a longdouble array of finite values)."""
    _, e = np.frexp(exact.astype(np.longdouble))
    ulp = np.ldexp(np.longdouble(1), np.maximum(e - 53, -1074))
    return np.abs(computed.astype(np.longdouble) - exact) / ulp


OVERFLOW = np.ldexp(np.longdouble(1), 1024) * (1 - np.longdouble(2) ** -54)
"""The exact values from which a double result rounds to infinity."""


def nonfinite(name: str, x: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """Arguments whose double result is NaN or infinite."""
    if name == "exp":
        return np.isnan(x) | (exact >= OVERFLOW)
    if name == "tanh":
        return np.isnan(x)
    if name == "asin":
        return ~(np.abs(x) <= 1.0)
    return ~np.isfinite(x)


def measure(name: str, x: np.ndarray, computed: np.ndarray, exact: np.ndarray) -> float:
    """The largest error in ulps; the non-finite cases must be exactly as IEEE-754 says."""
    bad = nonfinite(name, x, exact)
    if name == "exp":
        np.testing.assert_array_equal(computed[exact >= OVERFLOW], np.inf)
        assert np.isnan(computed[np.isnan(x)]).all()
    else:
        assert np.isnan(computed[bad]).all()
    assert np.isfinite(computed[~bad]).all(), x[~bad][~np.isfinite(computed[~bad])][:5]
    return float(ulp_errors(computed[~bad], exact[~bad]).max())


def _mp_of_longdouble(a: np.longdouble) -> mpmath.mpf:
    """``a`` exactly: its 64-bit significand as an integer, and its exponent."""
    m, e = np.frexp(a)
    return mpmath.ldexp(int(np.ldexp(m, 64)), int(e) - 64)


def _mp_ulps(c: float, b: mpmath.mpf) -> float:
    if b == 0:
        assert c == 0
        return 0.0
    ulp = mpmath.ldexp(1, max(mpmath.frexp(b)[1] - 53, -1074))
    return float(abs(mpmath.mpf(c) - b) / ulp)


@pytest.mark.parametrize("name", list(MAX_ULPS))
def test_kernel_accuracy_over_a_million_arguments(name):
    x = arguments(name)
    assert x.size >= 1_000_000
    computed = _core.math_kernel(name, x)
    with np.errstate(all="ignore"):
        exact = EXACT[name](x.astype(np.longdouble))
    worst = measure(name, x, computed, exact)
    print(f"\n{name}: max error {worst:.4f} ulp over {x.size} arguments")
    assert worst <= MAX_ULPS[name]


@pytest.mark.parametrize("name", list(MAX_ULPS))
def test_extended_precision_reference_agrees_with_mpmath(name):
    """The bulk reference is exact to ``2^-61`` on a sample of each set (edge cases included),
    and the kernel's error measured with mpmath itself stays within the bound."""
    x = arguments(name)
    rng = np.random.default_rng(99)
    sample = np.concatenate([x[-60:], rng.choice(x[:-60], 3000, replace=False)])
    with np.errstate(all="ignore"):
        ld = EXACT[name](sample.astype(np.longdouble))
    keep = ~nonfinite(name, sample, ld)
    sample, ld = sample[keep], ld[keep]
    mpmath.mp.prec = MPMATH_BITS
    f = MP[name]
    exact = [f(mpmath.mpf(float(v))) for v in sample]
    for v, a, b in zip(sample, ld, exact, strict=True):
        if abs(b) < mpmath.ldexp(1, -1100):  # far below the doubles: both round to zero there
            assert abs(a) < np.ldexp(np.longdouble(1), -1075), v
            continue
        rel = abs(_mp_of_longdouble(a) / b - 1)
        assert rel < mpmath.mpf(2) ** -61, f"{name}({v!r}): long double {a!r} vs mpmath {b}"
    computed = _core.math_kernel(name, sample)
    worst = max(_mp_ulps(float(c), b) for c, b in zip(computed, exact, strict=True))
    assert worst <= MAX_ULPS[name]
    # Both references measure the same errors.
    assert abs(worst - float(ulp_errors(computed, ld).max())) < 1e-3


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_near_multiples_of_pi_over_2_against_mpmath(name):
    """Where sin or cos nearly vanishes the reduction must keep the small result's relative
    accuracy: the doubles nearest to ``k pi/2`` for ``k`` up to 20,000 and their neighbours."""
    x = _pi_half_multiples(20_000)
    computed = _core.math_kernel(name, x)
    mpmath.mp.prec = MPMATH_BITS + 200  # k pi/2 - x cancels about 60 bits
    f = MP[name]
    worst = max(_mp_ulps(float(c), f(mpmath.mpf(float(v)))) for v, c in zip(x, computed, strict=True))
    print(f"\n{name} near k pi/2: max error {worst:.4f} ulp over {x.size} arguments")
    assert worst <= MAX_ULPS[name]


@pytest.mark.parametrize(("lanes", "scalar"), [("sin_lanes", "sin"), ("cos_lanes", "cos"), ("exp_lanes", "exp")])
def test_vectorised_lanes_are_the_scalar_kernels_bit_for_bit(lanes, scalar):
    x = arguments(scalar)
    a = _core.math_kernel(lanes, x)
    b = _core.math_kernel(scalar, x)
    np.testing.assert_array_equal(a.view(np.uint64)[~np.isnan(b)], b.view(np.uint64)[~np.isnan(b)])
    assert np.isnan(a[np.isnan(b)]).all()


def test_tanh_lanes_are_the_scalar_kernel_bit_for_bit():
    x = arguments("tanh")
    a, b = _core.math_kernel("tanh_lanes", x), _core.math_kernel("tanh", x)
    np.testing.assert_array_equal(a.view(np.uint64)[~np.isnan(b)], b.view(np.uint64)[~np.isnan(b)])


def test_signed_zeros_and_exact_cases():
    z = np.array([0.0, -0.0])
    for name in ("sin", "tanh", "asin"):
        np.testing.assert_array_equal(np.signbit(_core.math_kernel(name, z)), [False, True])
    np.testing.assert_array_equal(_core.math_kernel("cos", z), [1.0, 1.0])
    np.testing.assert_array_equal(_core.math_kernel("exp", z), [1.0, 1.0])
    np.testing.assert_array_equal(_core.math_kernel("asin", np.array([1.0, -1.0])), [math.pi / 2, -math.pi / 2])
    np.testing.assert_array_equal(_core.math_kernel("tanh", np.array([np.inf, -np.inf])), [1.0, -1.0])
    np.testing.assert_array_equal(_core.math_kernel("exp", np.array([-np.inf, np.inf])), [0.0, np.inf])
    assert np.isnan(_core.math_kernel("sin", np.array([np.inf, -np.inf, np.nan]))).all()
    assert np.isnan(_core.math_kernel("asin", np.array([1.0 + 2**-52, -2.0, np.nan]))).all()


def test_sqrt_is_correctly_rounded():
    x = np.abs(np.random.default_rng(6).standard_normal(100_000)) * 10.0 ** np.arange(-150, 150, 3).repeat(1000)
    np.testing.assert_array_equal(_core.math_kernel("sqrt", x), np.sqrt(x))


def test_unknown_kernel_is_a_parameter_error():
    from quadctl.errors import ParameterError

    with pytest.raises(ParameterError, match="name must be one of"):
        _core.math_kernel("log", np.array([1.0]))
