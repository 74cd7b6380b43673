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
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields

from .. import _core
from ..errors import ParameterError

__all__ = ["QuadParams", "Gains", "check_real", "check_with_the_core", "rbf_centers"]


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


def rbf_centers(nodes: int) -> tuple[float, ...]:
    """``nodes`` RBF centers (eq. 18) evenly spaced over the paper's [-1.5, 1.5]: ``c_j = -1.5 +
    j d`` with ``d = 3 / (J - 1)``, for a network of ``J = nodes`` hidden nodes (7, the
    paper's, 15, 31 or 63: ``Gains(centers=quadctl.rbf_centers(31))``). At 7 these are the
    paper's centers; evenly spaced, they take the core's factored basis."""
    sizes = tuple(_GAIN_ROWS["centers"]["lengths"])
    if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes not in sizes:
        raise ParameterError(f"rbf_centers: nodes must be one of {', '.join(map(str, sizes))}, got {nodes!r}", "nodes")
    d = 3.0 / (nodes - 1)
    return tuple(-1.5 + j * d for j in range(nodes))


def check_with_the_core(owner: str, prefix: str, check: Callable[[object], object], config: object) -> None:
    """Run the core's check ``check`` (``_core.validate_params``, ...) on ``config``; its error,
    about field ``prefix.name``, is raised again as ``owner.name`` (``QuadParams.m``) with the
    core's reason (the range)."""
    try:
        check(config)
    except ParameterError as exc:
        if exc.field is None or not exc.field.startswith(prefix + "."):
            raise
        raise exc.renamed(f"{owner}.{exc.field[len(prefix) + 1 :]}") from None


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


_GAIN_ROWS = {row["name"]: row for row in _core.gain_fields()}
"""The core's gain table by name: the kinds and lengths ``Gains`` checks its fields against."""


@dataclass(frozen=True)
class Gains:
    """Gains of every controller quadctl implements; the defaults are the paper's values.

    Proposed controller (section 3 and Example 4.1): ``lam, kv, adapt, sigma, centers`` (the
    RBFNN position law, eqs. 14-21), ``k_w, rho_w, a_w`` (outer attitude loop, eqs. 27/31),
    ``k_n, rho_n, a_n`` (inner loop, eqs. 29/32). The command filter of phi_r, theta_r:
    ``filter_wn, filter_zeta``; the thrust floor ``thrust_min_ratio``. Comparison controllers
    (docs/algorithm.md section 11): backstepping ``bs_k1, bs_k2, bs_lambda`` and nonlinear
    H-infinity weights ``hinf_w1, hinf_w2, hinf_w3, hinf_wu``. Geometric SE(3) controller
    ``se3`` (defaults of RotorPy's SE3Control): ``se3_kp_xy, se3_kp_z, se3_kd_xy, se3_kd_z,
    se3_kr, se3_kw``. Real-vehicle features of the paper's structure, each off at its default:
    ``tilt_max, adapt_sigma, adapt_emod, w_max, network_inputs, accel_ff``.

    Each field's unit, default and range are the core's gain table (``quadctl._core.gain_fields()``,
    printed by ``python3 -m quadctl.model.gain_table``; docs/controllers.md, "Every gain"): a value
    outside its range is refused by the core's own check, naming ``Gains.<name>``.
    """

    lam: float = 3.0
    """Lambda = lam I of the sliding variable gamma = e_d + Lambda e (eq. 14). [1/s]"""
    kv: float = 15.0
    """K_v, the gain of gamma in the desired acceleration (eq. 20). [1/s]"""
    adapt: float = 100.0
    """A = adapt I, the adaptation rate of the network's weights (eq. 21). [1/s^2]"""
    sigma: float = 5.0
    """Width of the Gaussian basis functions (eq. 18). [as X]"""
    centers: tuple[float, ...] = (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)
    """Centers c_j of the J = 7, 15, 31 or 63 basis functions, each repeated over every input (eq. 18). [as X]"""
    k_w: float = 100.0
    """Outer-loop gain: sliding variable e + k_w int e (eq. 27) and v (eq. 31). [1/s]"""
    rho_w: float = 5.0
    """Outer-loop switching gain, times the sigmoid (eq. 31). [rad/s]"""
    a_w: float = 500.0
    """Width of the outer loop's sigmoid, the smoothed sign of eq. (31). [rad]"""
    k_n: float = 20.0
    """Inner-loop gain: sliding variable e_v + k_n int e_v (eq. 29) and the torque (eq. 32). [1/s]"""
    rho_n: float = 25.0
    """Inner-loop switching gain, times the sigmoid (eq. 32). [N m]"""
    a_n: float = 10.0
    """Width of the inner loop's sigmoid, the smoothed sign of eq. (32). [rad/s]"""
    filter_wn: float = 100.0
    """Natural frequency of the command filter that gives phi_r, theta_r two derivatives. [rad/s]"""
    filter_zeta: float = 1.0
    """Damping ratio of the command filter. [-]"""
    thrust_min_ratio: float = 0.05
    """Floor of the commanded thrust, as a share of m g. [-]"""
    bs_k1: float = 4.0
    """Backstepping gain of the position error e1 (bs-nlhinf, intbs-nlhinf). [1/s]"""
    bs_k2: float = 11.0
    """Backstepping gain of the velocity error e2 (bs-nlhinf, intbs-nlhinf). [1/s]"""
    bs_lambda: float = 10.0
    """Gain of the integral of e1 in integral backstepping (intbs-nlhinf). [1/s^2]"""
    hinf_w1: float = 1.0
    """H-infinity weight w1: k = sqrt(w2^2 + 2 w1 w3) / w1, K_P and K_I scale with w3 / w1. [-]"""
    hinf_w2: float = 20.0
    """H-infinity weight w2 of the attitude error rate. [-]"""
    hinf_w3: float = 50.0
    """H-infinity weight w3 of the attitude error's integral (intbs-nlhinf; bs-nlhinf uses 0). [-]"""
    hinf_wu: float = 0.5
    """H-infinity weight wu of the torque: X = M^-1 (C + wu^-2 I). [-]"""
    se3_kp_xy: float = 6.5
    """SE(3) position stiffness along x and y. [1/s^2]"""
    se3_kp_z: float = 15.0
    """SE(3) position stiffness along z. [1/s^2]"""
    se3_kd_xy: float = 4.0
    """SE(3) velocity damping along x and y. [1/s]"""
    se3_kd_z: float = 9.0
    """SE(3) velocity damping along z. [1/s]"""
    se3_kr: float = 544.0
    """SE(3) attitude stiffness kR per unit inertia. [1/s^2]"""
    se3_kw: float = 46.64
    """SE(3) body-rate damping kw per unit inertia. [1/s]"""
    tilt_max: float = 0.0
    """Tilt cone of the thrust-vector command used instead of eq. (25); 0: eq. (25). [rad]"""
    adapt_sigma: float = 0.0
    """sigma-modification of eq. (21): the leak adapt_sigma W in A (p gamma^T - leak); 0: off. [s]"""
    adapt_emod: float = 0.0
    """e-modification of eq. (21): the leak adapt_emod norm(gamma) W; 0: off. [s^2/m]"""
    w_max: float = 0.0
    """Bound on the Frobenius norm of the weights W, kept by projection; 0: none. [m/s^2]"""
    network_inputs: str = "paper"
    """What the network reads: paper, eq. (18)'s 15 inputs; errors, the 12 origin-free ones. [-]"""
    accel_ff: float = 0.0
    """Share of the reference acceleration fed forward into eq. (20); 0: the paper's law. [-]"""

    def __post_init__(self) -> None:
        """Types and shapes here, by the kind of each gain in the core's table; the ranges are
        the core's (``Gains::validate``)."""
        for f in fields(self):
            row = _GAIN_ROWS.get(f.name)
            kind = None if row is None else row["kind"]
            value = getattr(self, f.name)
            if kind == "number":
                object.__setattr__(self, f.name, check_real("Gains", f.name, value))
            elif kind == "numbers":
                assert row is not None
                length = None if row.get("lengths") else row["length"]
                object.__setattr__(self, f.name, self._numbers(f.name, value, length))
            elif kind == "choice" and not isinstance(value, str):
                assert row is not None
                choices = ", ".join(map(repr, row["choices"] or ()))
                field = f"Gains.{f.name}"
                raise ParameterError(f"{field} must be one of {choices}, got {value!r}", field)
        check_with_the_core("Gains", "gains", _core.validate_gains, self.as_dict())

    @staticmethod
    def _numbers(name: str, value: object, length: int | None) -> tuple[float, ...]:
        field = f"Gains.{name}"
        # ``length`` None: the count may vary (the centers: the network's size), which the
        # core checks.
        count = "" if length is None else f"{length} "
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            raise ParameterError(f"{field} must be a sequence of {count}numbers", field)
        values = tuple(check_real("Gains", name, v) for v in value)
        if length is not None and len(values) != length:
            raise ParameterError(f"{field} must have exactly {length} values, got {len(values)}", field)
        return values

    def as_dict(self) -> dict[str, object]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
