"""Classical fixed-step fourth-order Runge-Kutta integration (docs/algorithm.md section 5).

The closed loop integrates the plant over one control period ``h`` with ``substeps`` RK4 steps
of ``dt = h / substeps``; sub-step ``j`` starts at ``t_k + j * dt``. The control, disturbance
force and torque are held over the period (zero-order hold) by the caller, which passes a
right-hand side ``f(t, s)`` with them bound; only the time-dependent model uncertainty sees the
stage times ``t, t + dt/2, t + dt/2, t + dt``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["rk4_step", "rk4_period"]

RightHandSide = Callable[[float, np.ndarray], np.ndarray]


def rk4_step(f: RightHandSide, t: float, s: np.ndarray, dt: float) -> np.ndarray:
    """One classical RK4 step of size ``dt`` from ``(t, s)``: ``s + dt/6 (k1 + 2 k2 + 2 k3 + k4)``."""
    half = dt / 2.0
    k1 = f(t, s)
    k2 = f(t + half, s + half * k1)
    k3 = f(t + half, s + half * k2)
    k4 = f(t + dt, s + dt * k3)
    return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_period(f: RightHandSide, t: float, s: np.ndarray, h: float, substeps: int = 1) -> np.ndarray:
    """Integrate over one control period ``[t, t + h]`` with ``substeps`` RK4 steps of ``h / substeps``."""
    dt = h / substeps
    for j in range(substeps):
        s = rk4_step(f, t + j * dt, s, dt)
    return s
