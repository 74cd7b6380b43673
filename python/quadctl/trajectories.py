"""Reference trajectories evaluated by the core: what a controller is asked to track."""

from __future__ import annotations

import numpy as np

from . import _core
from ._bridge import trajectory_config
from .errors import ParameterError
from .scenario import Harmonic, Waypoints

__all__ = ["sample_reference"]


def sample_reference(trajectory: Harmonic | Waypoints, t: float | np.ndarray) -> np.ndarray:
    """The reference at time(s) ``t``: rows ``[xi_r, xi_r_d, xi_r_dd, psi_r, psi_r_d, psi_r_dd]``
    (the ``reference`` argument of :meth:`quadctl.Controller.update`). A scalar ``t`` gives ``(12,)``,
    an array of ``n`` times ``(n, 12)``."""
    if not isinstance(trajectory, (Harmonic, Waypoints)):
        raise ParameterError(f"trajectory must be a Harmonic or a Waypoints, got {type(trajectory).__name__}")
    times = np.asarray(t, dtype=np.float64)
    if times.ndim > 1:
        raise ParameterError(f"t must be a number or a 1-D array, got shape {times.shape}")
    out = _core.sample_trajectory(trajectory_config(trajectory), np.ascontiguousarray(np.atleast_1d(times)))
    return out[0] if times.ndim == 0 else out
