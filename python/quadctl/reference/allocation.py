"""Saturation-aware control allocation (docs/algorithm.md section 9.7), written from the
description: the allocation matrix of the layout is solved numerically here, where the core
uses closed forms.

The squared rotor speeds are linear in ``[T, M_b]``: ``w = w_T + w_rp + w_y``. In turn: the
roll/pitch part is scaled down if it spreads the rotors wider than ``[omega_min^2,
omega_max^2]``; the thrust part is moved as little as possible to fit every rotor; the yaw part
is scaled by the largest factor in ``[0, 1]`` that keeps every rotor inside.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.labels import FLAG_ATTITUDE_SATURATED, FLAG_THRUST_LIMIT, FLAG_YAW_SATURATED
from ..model.params import QuadParams
from ..model.vehicles import Actuators
from .dynamics import body_moment_to_tau, tau_to_body_moment
from .plant import _allocation, rotor_wrench

__all__ = ["allocate"]


def allocate(
    act: Actuators, params: QuadParams, control: Sequence[float], eta: Sequence[float]
) -> tuple[list[float], list[float], int, list[bool]]:
    """``(control made [T, tau], rotor commands (rad/s), flags, saturated roll/pitch/yaw axes)``
    for the command ``control = [T, tau]`` at attitude ``eta``."""
    b = _allocation(act.layout, params)
    m_b = tau_to_body_moment(eta, control[1:4]).tolist()
    w_t = np.linalg.solve(b, [float(control[0]), 0.0, 0.0, 0.0])
    w_rp = np.linalg.solve(b, [0.0, m_b[0], m_b[1], 0.0])
    w_y = np.linalg.solve(b, [0.0, 0.0, 0.0, m_b[2]])
    lo, hi = act.omega_min**2, act.omega_max**2
    flags = 0
    axes = [False, False, False]

    spread = float(w_rp.max() - w_rp.min())
    if spread > hi - lo:
        w_rp = w_rp * ((hi - lo) / spread)
        flags |= FLAG_ATTITUDE_SATURATED
        axes[0], axes[1] = m_b[0] != 0.0, m_b[1] != 0.0
    t = float(w_t.mean())
    moved = min(max(t, lo - float(w_rp.min())), hi - float(w_rp.max()))
    if moved != t:
        flags |= FLAG_THRUST_LIMIT
    base = moved + w_rp
    bounds = [1.0]
    for i in range(4):
        if w_y[i] > 0:
            bounds.append((hi - base[i]) / w_y[i])
        elif w_y[i] < 0:
            bounds.append((lo - base[i]) / w_y[i])
    s = max(min(bounds), 0.0)
    if s < 1.0:
        flags |= FLAG_YAW_SATURATED
        axes[2] = True
    w = np.clip(base + s * w_y, lo, hi)
    wrench = rotor_wrench(act.layout, w.tolist(), params)
    tau = body_moment_to_tau(eta, wrench[1:4]).tolist()
    return [wrench[0], *tau], np.sqrt(w).tolist(), flags, axes
