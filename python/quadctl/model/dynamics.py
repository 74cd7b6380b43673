"""The quadrotor model of the Rust core, callable from Python (eqs. 1, 6, 9, 10, 12, 26).

Each function validates its inputs and raises :class:`quadctl.errors.ParameterError` naming
the argument for a wrong shape or a bad parameter.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import _core
from .config import params_config
from .params import QuadParams

__all__ = ["mass_matrix", "coriolis_matrix", "state_derivative", "rotor_mix", "rotor_unmix"]

_DEFAULT = QuadParams()
ArrayLike = Sequence[float] | np.ndarray


def _p(params: QuadParams) -> dict[str, float]:
    return params_config(params)


def mass_matrix(eta: ArrayLike, params: QuadParams = _DEFAULT) -> np.ndarray:
    """``M(eta)`` of eq. (10), ``(3, 3)``."""
    return _core.mass_matrix(_f64(eta), _p(params))


def coriolis_matrix(eta: ArrayLike, eta_dot: ArrayLike, params: QuadParams = _DEFAULT) -> np.ndarray:
    """``C(eta, eta_dot)`` of eq. (9) (the form in paper-notes.md), ``(3, 3)``."""
    return _core.coriolis_matrix(_f64(eta), _f64(eta_dot), _p(params))


def state_derivative(
    t: float,
    state: ArrayLike,
    thrust: float,
    tau: ArrayLike,
    params: QuadParams = _DEFAULT,
    force: ArrayLike = (0.0, 0.0, 0.0),
    torque: ArrayLike = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """The 12-state derivative for thrust ``T`` and torques ``tau``, with the disturbance force
    ``D_xi`` (N) and torque ``D_eta`` (N m) subtracted as in eqs. (12) and (26). No
    uncertainty term."""
    return _core.state_derivative(
        float(t), _f64(state), float(thrust), _f64(tau), _p(params), _f64(force), _f64(torque), False
    )


def rotor_mix(omega_sq: ArrayLike, params: QuadParams = _DEFAULT) -> np.ndarray:
    """Eq. (1): squared rotor speeds ``[O1^2 .. O4^2]`` to ``[T, tau1, tau2, tau3]``."""
    return _core.mix(_f64(omega_sq), _p(params))


def rotor_unmix(control: ArrayLike, params: QuadParams = _DEFAULT) -> np.ndarray:
    """Inverse of eq. (1): ``[T, tau1, tau2, tau3]`` to squared rotor speeds (negative when infeasible)."""
    return _core.unmix(_f64(control), _p(params))


def _f64(x: ArrayLike) -> np.ndarray | list[float]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        # Let the core produce the error message that names the argument.
        return list(np.ravel(a)) if a.ndim > 1 else [float(a)]
    return np.ascontiguousarray(a)
