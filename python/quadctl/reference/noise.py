"""Counter-based Gaussian noise: splitmix64 hashing and the Box-Muller transform.

docs/algorithm.md section 7. Channel ``c`` (0..5: forces x, y, z, torques phi, theta, psi) of
control period ``k`` gets the standard normal ``normal(seed, k, c)``, a pure function of
``(seed, k, c)`` (random access, no generator state)::

    splitmix64(x):            # all arithmetic modulo 2^64
        z = x + 0x9E3779B97F4A7C15
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9
        z = (z ^ (z >> 27)) * 0x94D049BB133111EB
        return z ^ (z >> 31)
    uniform(seed, i) = (splitmix64(seed ^ splitmix64(i)) >> 11) * 2^-53     # in [0, 1)
    pair j = 3 k + c // 2, u1 = uniform(seed, 2 j), u2 = uniform(seed, 2 j + 1)
    radius = sqrt(-2 ln(1 - u1)), angle = 2 pi u2
    n(seed, k, c) = radius * cos(angle) if c is even else radius * sin(angle)

The scalar functions use Python integers masked to 64 bits. :func:`noise_block` hashes with
numpy ``uint64`` arrays (whose arithmetic wraps modulo 2^64), then applies the Box-Muller
transform with :mod:`math`, the C library's ``log``/``cos``/``sin``: numpy's own (SIMD)
versions of these functions may differ in the last bit, and the block must equal the scalar
:func:`normal` bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHANNELS", "splitmix64", "uniform", "normal", "noise_block"]

CHANNELS = 6
"""Noise channels per control period: ``[D_xi_x, D_xi_y, D_xi_z, D_eta_1, D_eta_2, D_eta_3]``."""

_MASK = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_MUL1 = 0xBF58476D1CE4E5B9
_MUL2 = 0x94D049BB133111EB
_TWO_POW_M53 = 2.0**-53


def splitmix64(x: int) -> int:
    """The splitmix64 finalizer of ``x`` (a 64-bit unsigned integer), all arithmetic modulo 2^64."""
    z = (x + _GOLDEN) & _MASK
    z = ((z ^ (z >> 30)) * _MUL1) & _MASK
    z = ((z ^ (z >> 27)) * _MUL2) & _MASK
    return z ^ (z >> 31)


def uniform(seed: int, i: int) -> float:
    """The ``i``-th uniform number in ``[0, 1)`` of stream ``seed``: 53 high bits of a double hash."""
    return (splitmix64((seed & _MASK) ^ splitmix64(i & _MASK)) >> 11) * _TWO_POW_M53


def _box_muller(u1: float, u2: float) -> tuple[float, float]:
    radius = math.sqrt(-2.0 * math.log(1.0 - u1))
    angle = 2.0 * math.pi * u2
    return radius * math.cos(angle), radius * math.sin(angle)


def normal(seed: int, k: int, c: int) -> float:
    """Standard normal of channel ``c`` (0..5) in control period ``k`` for ``seed``."""
    j = 3 * k + c // 2
    cos_part, sin_part = _box_muller(uniform(seed, 2 * j), uniform(seed, 2 * j + 1))
    return cos_part if c % 2 == 0 else sin_part


def _splitmix64_array(x: np.ndarray) -> np.ndarray:
    z = x + np.uint64(_GOLDEN)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(_MUL1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(_MUL2)
    return z ^ (z >> np.uint64(31))


def noise_block(seed: int, n_periods: int) -> np.ndarray:
    """Standard normals of periods ``k = 0 .. n_periods - 1``, shape ``(n_periods, 6)``.

    Row ``k``, column ``c`` equals :func:`normal` ``(seed, k, c)`` exactly. Period ``k`` uses the
    counters ``i = 6k .. 6k + 5``: pair ``p`` (columns ``2p, 2p + 1``) takes ``u1 = uniform(6k + 2p)``
    and ``u2 = uniform(6k + 2p + 1)``.
    """
    n_periods = int(n_periods)
    if n_periods < 0:
        raise ValueError(f"n_periods must be >= 0, got {n_periods}")
    counters = np.arange(CHANNELS * n_periods, dtype=np.uint64)
    hashed = _splitmix64_array(np.uint64(seed & _MASK) ^ _splitmix64_array(counters))
    uniforms = ((hashed >> np.uint64(11)).astype(np.float64) * _TWO_POW_M53).tolist()
    out = np.empty(CHANNELS * n_periods)
    for q in range(0, CHANNELS * n_periods, 2):
        out[q], out[q + 1] = _box_muller(uniforms[q], uniforms[q + 1])
    return out.reshape(n_periods, CHANNELS)
