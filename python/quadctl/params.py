"""Physical parameters of the quadrotor and controller gains.

Both are frozen dataclasses: a scenario carries one of each, and a modified copy is made with
``dataclasses.replace`` (or :meth:`Scenario.replace`). Every field is validated on construction,
so a bad value fails where it is written, with the field's name and its allowed range.

Where the rules live: every range and every rule across fields is the Rust core's (the
``validate`` functions of ``quadctl-core``, which Rust programs, the C ABI and Python all go
through). Python checks only what the core cannot see, the Python types (:func:`check_real`),
and asks the core for the rest (:func:`check_with_the_core`), naming the field as the caller
wrote it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, fields

from . import _core
from .errors import ParameterError

__all__ = ["QuadParams", "Gains", "check_real", "check_finite", "check_with_the_core"]


def check_real(owner: str, name: str, value: object) -> float:
    """``value`` as a float if it is a real number: an ``int``, a ``float``, a numpy integer or
    float of any width (``numbers.Real``), not a ``bool``, a string or a complex number; else
    raise naming ``owner.name``. Its range is the core's to check. An integer too large for a
    float becomes an infinity of its sign, which the core refuses with its range."""
    field = f"{owner}.{name}" if owner else name
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{field} must be a real number, got {type(value).__name__}", field)
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def check_finite(owner: str, name: str, value: object) -> float:
    """Return ``value`` as a float, or raise naming ``owner.name`` if it is not a finite number."""
    value = check_real(owner, name, value)
    if not math.isfinite(value):
        raise ParameterError(f"{owner}.{name} must be finite, got {value!r}", f"{owner}.{name}")
    return value


def check_with_the_core(owner: str, prefix: str, check: Callable[[object], object], config: object) -> None:
    """Run the core's check ``check`` (``_core.validate_params``, ...) on ``config``; its error,
    about field ``prefix.name``, is raised again as ``owner.name`` (``QuadParams.m``) with the
    core's reason (the range)."""
    try:
        check(config)
    except ParameterError as exc:
        if exc.field is None or not exc.field.startswith(prefix + "."):
            raise
        field = f"{owner}.{exc.field[len(prefix) + 1 :]}"
        raise ParameterError(f"{field} {exc.reason}", field) from None


@dataclass(frozen=True)
class QuadParams:
    """The quadrotor of the paper's Table 1, plus the rotor model of eq. (1).

    ``b`` and ``kappa`` are not in the paper (its scenarios command ``T, tau`` directly); the
    defaults are Luukkonen's (2011) thrust and drag-torque coefficients. They only serve to
    report the rotor speeds a flight needs; ``omega_max`` (rad/s) is the speed limit that the
    rotor-feasibility metric checks against.
    """

    m: float = 0.74
    g: float = 9.81
    d: float = 0.2
    ixx: float = 0.004
    iyy: float = 0.004
    izz: float = 0.0084
    b: float = 2.98e-6
    kappa: float = 1.14e-7
    omega_max: float = 1200.0

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``QuadParams::validate``)."""
        for f in fields(self):
            object.__setattr__(self, f.name, check_real("QuadParams", f.name, getattr(self, f.name)))
        check_with_the_core("QuadParams", "params", _core.validate_params, self.as_dict())

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Gains:
    """Gains of every controller quadctl implements; the defaults are the paper's values.

    Proposed controller (section 3 and Example 4.1):
      ``lam`` (Lambda, eq. 14), ``kv`` (K_v, eq. 20), ``adapt`` (A, eq. 21), ``sigma`` and
      ``centers`` (eq. 18, J = len(centers) = 7), ``k_w, rho_w, a_w`` (outer loop, eqs. 27/31,
      sigmoid width), ``k_n, rho_n, a_n`` (inner loop, eqs. 29/32).
    Command filter of phi_r, theta_r: ``filter_wn`` (rad/s), ``filter_zeta``.
    ``thrust_min_ratio``: the commanded thrust is floored at ``thrust_min_ratio * m * g``.
    Comparison controllers (docs/algorithm.md section 11, docs/controllers.md for the reasoning):
      backstepping ``bs_k1, bs_k2`` and integral ``bs_lambda``; nonlinear H-infinity weights
      ``hinf_w1, hinf_w2, hinf_w3, hinf_wu``.
    Geometric SE(3) controller ``se3`` (docs/controllers.md; defaults of RotorPy's SE3Control):
      position ``se3_kp_xy, se3_kp_z`` (1/s^2) and ``se3_kd_xy, se3_kd_z`` (1/s); attitude, per
      unit inertia, ``se3_kr`` (1/s^2) and ``se3_kw`` (1/s).
    Real-vehicle features of the paper's structure, each off at its default (docs/controllers.md):
      ``tilt_max`` (rad; > 0: the thrust vector in that cone instead of eq. 25), ``adapt_sigma``
      and ``adapt_emod`` (sigma- and e-modification of eq. 21), ``w_max`` (projection of the
      weights to ``||W|| <= w_max``; 0: none), ``network_inputs`` (``"errors"``: origin-free),
      ``accel_ff`` (share of the reference acceleration fed forward into eq. 20).
    """

    lam: float = 3.0
    kv: float = 15.0
    adapt: float = 100.0
    sigma: float = 5.0
    centers: tuple[float, ...] = (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)
    k_w: float = 100.0
    rho_w: float = 5.0
    a_w: float = 500.0
    k_n: float = 20.0
    rho_n: float = 25.0
    a_n: float = 10.0
    filter_wn: float = 100.0
    filter_zeta: float = 1.0
    thrust_min_ratio: float = 0.05
    bs_k1: float = 4.0
    bs_k2: float = 11.0
    bs_lambda: float = 10.0
    hinf_w1: float = 1.0
    hinf_w2: float = 20.0
    hinf_w3: float = 50.0
    hinf_wu: float = 0.5
    se3_kp_xy: float = 6.5
    se3_kp_z: float = 15.0
    se3_kd_xy: float = 4.0
    se3_kd_z: float = 9.0
    se3_kr: float = 544.0
    se3_kw: float = 46.64
    tilt_max: float = 0.0
    adapt_sigma: float = 0.0
    adapt_emod: float = 0.0
    w_max: float = 0.0
    network_inputs: str = "paper"
    accel_ff: float = 0.0

    def __post_init__(self) -> None:
        """Types and shapes here; the ranges are the core's (``Gains::validate``)."""
        for f in fields(self):
            if f.name not in ("centers", "network_inputs"):
                object.__setattr__(self, f.name, check_finite("Gains", f.name, getattr(self, f.name)))
        if not isinstance(self.network_inputs, str):
            raise ParameterError(
                f"Gains.network_inputs must be one of {', '.join(map(repr, _core.NETWORK_INPUTS))}, "
                f"got {self.network_inputs!r}",
                "Gains.network_inputs",
            )
        centers = self.centers
        if isinstance(centers, (str, bytes)) or not hasattr(centers, "__iter__"):
            raise ParameterError("Gains.centers must be a sequence of 7 finite numbers")
        centers = tuple(check_finite("Gains", "centers", c) for c in centers)
        if len(centers) != 7:
            raise ParameterError(f"Gains.centers must have exactly 7 values (J = 7), got {len(centers)}")
        object.__setattr__(self, "centers", centers)
        check_with_the_core("Gains", "gains", _core.validate_gains, {**self.as_dict(), "centers": list(centers)})

    def as_dict(self) -> dict[str, object]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
