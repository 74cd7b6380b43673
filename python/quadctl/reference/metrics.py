"""Flight metrics over a flight's arrays: tracking errors, recovery after disturbances,
control effort and rotor feasibility, in numpy. The Rust core computes the same metrics while it
flies (``quadctl_core::metrics``); this is their reference, which the reference backend's flights
carry and the tests hold the core's against. Users reach it as :mod:`quadctl.metrics`.

Every metric is a plain numpy reduction over a flight's recorded arrays, defined in
``docs/metrics.md`` (formula, unit and edge cases). Sums use the rectangle rule with the weight
``h = t[1] - t[0]`` on every sample; the tracking error is ``e = reference - state``.

"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.labels import CHANNELS
from ..model.params import QuadParams
from ..model.scenario import Scenario
from ..model.vehicles import Actuators

__all__ = [
    "AT_LIMIT_TOLERANCE",
    "METRIC_KEYS",
    "METRIC_UNITS",
    "compute_metrics",
    "onsets_of",
    "rotor_squared_speeds",
    "body_moments",
]

Onsets = Mapping[str, float] | Iterable[Any]

AT_LIMIT_TOLERANCE = 1e-9
"""A rotor command within this share of ``omega_max`` of a speed limit sits at that limit (an
allocation that fills a rotor's range lands on the limit to within rounding)."""

METRIC_UNITS: dict[str, str] = {
    "pos_rms": "m",
    "pos_rms_total": "m",
    "pos_max": "m",
    "pos_max_total": "m",
    "att_rms": "rad",
    "att_rms_total": "rad",
    "att_max": "rad",
    "att_max_total": "rad",
    "pos_rms_after_transient": "m",
    "pos_rms_after_transient_total": "m",
    "pos_max_after_transient": "m",
    "pos_max_after_transient_total": "m",
    "att_rms_after_transient": "rad",
    "att_rms_after_transient_total": "rad",
    "att_max_after_transient": "rad",
    "att_max_after_transient_total": "rad",
    "pos_iae": "m s",
    "pos_ise": "m^2 s",
    "att_iae": "rad s",
    "att_ise": "rad^2 s",
    "steady_state_pos": "m",
    "steady_state_pos_total": "m",
    "steady_state_att": "rad",
    "steady_state_att_total": "rad",
    "final_pos_error": "m",
    "final_att_error": "rad",
    "recovery": "s",
    "control_effort": "N^2 s, (N m)^2 s",
    "chattering": "N, N m",
    "rotor_speed_max": "rad/s",
    "rotor_infeasible_share": "1",
    "rotor_negative_share": "1",
    "rotor_over_limit_share": "1",
    "rotor_at_min_share": "1",
    "rotor_at_max_share": "1",
}
"""The unit of each metric (vectors: the unit of every component; ``control_effort`` and
``chattering`` are in N-based units for ``T`` and N m-based units for the three torques)."""

METRIC_KEYS: tuple[str, ...] = tuple(METRIC_UNITS)
"""Every key :func:`compute_metrics` returns, in its order."""


# --------------------------------------------------------------------------------------------
# Inputs
# --------------------------------------------------------------------------------------------


def _array(name: str, value: object, shape_tail: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(n" + "".join(f", {s}" for s in shape_tail) + ")"
        raise ParameterError(f"metrics: {name} must have shape {want}, got {arr.shape}")
    return arr


def _onset_list(onsets: Onsets | None) -> list[tuple[str | None, float]]:
    """Normalise ``onsets`` to a list of ``(channel, onset)`` pairs, in the order given."""
    if onsets is None:
        return []
    if isinstance(onsets, Mapping):
        items: Iterable[Any] = onsets.items()
    else:
        items = onsets
    out: list[tuple[str | None, float]] = []
    for item in items:
        if isinstance(item, (int, float, np.floating, np.integer)) and not isinstance(item, bool):
            channel, onset = None, item
        else:
            try:
                channel, onset = item
            except (TypeError, ValueError):
                raise ParameterError(
                    f"metrics: each onset must be a number or a (channel, time) pair, got {item!r}"
                ) from None
        onset = float(onset)
        if not math.isfinite(onset):
            raise ParameterError(f"metrics: onset times must be finite, got {onset!r}")
        out.append((None if channel is None else str(channel), onset))
    return out


def onsets_of(scenario: Scenario) -> list[tuple[str, float]]:
    """The ``(channel, onset)`` pairs of the scenario's step disturbances with a non-zero
    magnitude, in :data:`~quadctl.model.labels.CHANNELS` order."""
    d = scenario.disturbances
    return [(c, float(t)) for c, m, t in zip(CHANNELS, d.magnitude, d.onset, strict=True) if m != 0.0]


def body_moments(control: object, state: object) -> np.ndarray:
    """``[T, M_b]`` (n, 4) from ``[T, tau]``: the body moment ``M_b = W^-T tau`` that makes the
    generalized torque ``tau`` at each sample's attitude (docs/algorithm.md section 4)."""
    u = _array("control", control, (4,))
    x = _array("state", state, (12,))
    sf, cf = np.sin(x[:, 3]), np.cos(x[:, 3])
    st, ct = np.sin(x[:, 4]), np.cos(x[:, 4])
    q = (u[:, 3] + st * u[:, 1]) / ct
    return np.stack([u[:, 0], u[:, 1], cf * u[:, 2] + sf * q, cf * q - sf * u[:, 2]], axis=1)


def rotor_squared_speeds(control: object, params: QuadParams, state: object = None, layout: str = "+") -> np.ndarray:
    """Squared rotor speeds ``Omega_i^2`` (rad^2/s^2, shape (n, 4)) from ``[T, tau1, tau2, tau3]``
    by the closed-form inverse of the mixer, eq. (1), for the rotor ``layout`` (docs/algorithm.md
    section 4). With ``state`` the torques are the generalized ``tau`` and are turned into body
    moments at each sample's attitude first; without, they are taken as body moments.

    Negative values mean the command cannot be produced by any rotor speeds."""
    u = _array("control", control, (4,)) if state is None else body_moments(control, state)
    b, kappa, d = params.b, params.kappa, params.d
    thrust = u[:, 0] / (4.0 * b)
    yaw = u[:, 3] / (4.0 * kappa)
    if layout == "+":
        roll = u[:, 1] / (2.0 * d * b)
        pitch = u[:, 2] / (2.0 * d * b)
        rotors = [thrust + roll + yaw, thrust + pitch - yaw, thrust - roll + yaw, thrust - pitch - yaw]
    elif layout == "x":
        arm = d * math.sqrt(0.5)
        roll = u[:, 1] / (4.0 * arm * b)
        pitch = u[:, 2] / (4.0 * arm * b)
        rotors = [
            thrust + roll - pitch + yaw,
            thrust + roll + pitch - yaw,
            thrust - roll + pitch + yaw,
            thrust - roll - pitch - yaw,
        ]
    else:
        raise ParameterError(f"metrics: layout must be '+' or 'x', got {layout!r}")
    return np.stack(rotors, axis=1)


# --------------------------------------------------------------------------------------------
# Reductions
# --------------------------------------------------------------------------------------------


def _floats(v: np.ndarray) -> list[float]:
    return [float(x) for x in v]


def _rms_cols(e: np.ndarray) -> list[float]:
    if len(e) == 0:
        return [math.nan] * e.shape[1]
    return _floats(np.sqrt(np.mean(e * e, axis=0)))


def _rms_total(e: np.ndarray) -> float:
    if len(e) == 0:
        return math.nan
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))


def _max_cols(e: np.ndarray) -> list[float]:
    if len(e) == 0:
        return [math.nan] * e.shape[1]
    return _floats(np.max(np.abs(e), axis=0))


def _max_total(e: np.ndarray) -> float:
    if len(e) == 0:
        return math.nan
    return float(np.max(np.sqrt(np.sum(e * e, axis=1))))


def _recovery(
    t: np.ndarray, norm: np.ndarray, onsets: list[tuple[str | None, float]], band: float
) -> list[dict[str, Any]]:
    order = sorted(range(len(onsets)), key=lambda i: (onsets[i][1], i))
    times = sorted({onset for _, onset in onsets})
    outside = ~(norm <= band)  # a non-finite error counts as outside
    out: list[dict[str, Any]] = []
    for i in order:
        channel, onset = onsets[i]
        later = [x for x in times if x > onset]
        if later:
            in_window = (t >= onset) & (t < later[0])
        else:
            in_window = t >= onset
        idx = np.flatnonzero(in_window)
        if len(idx) == 0:
            rec: float | None = math.nan
        else:
            out_idx = idx[outside[idx]]
            if len(out_idx) == 0:
                rec = 0.0
            elif out_idx[-1] == idx[-1]:
                rec = None
            else:
                rec = float(t[out_idx[-1] + 1] - onset)
        out.append({"channel": channel, "onset": onset, "recovery_time": rec})
    return out


def compute_metrics(
    t: object,
    state: object,
    reference: object,
    control: object,
    params: QuadParams,
    onsets: Onsets | None,
    final_window: float = 5.0,
    recovery_band: float = 0.05,
    transient: float = 5.0,
    actuators: Actuators | None = None,
    rotor_commands: object = None,
) -> dict[str, Any]:
    """The metrics of docs/metrics.md over one flight's arrays.

    ``t (n,)`` s, uniformly spaced; ``state``, ``reference (n, 12)`` in the layout of
    :data:`~quadctl.model.labels.STATE_LABELS`; ``control (n, 4)`` ``[T, tau1, tau2, tau3]``;
    ``params`` supplies ``b, kappa, d, omega_max`` for the rotor metrics; ``onsets`` the
    disturbance onsets, as a mapping ``{channel: time}``, a sequence of ``(channel, time)``
    pairs or bare times. ``final_window`` (s), ``recovery_band`` (m) and ``transient`` (s) are
    the parameters of the steady-state, recovery and after-transient metrics. ``actuators``
    (the rotors' layout and limits; ``None``: the ``+`` layout of eq. (1) and ``[0,
    params.omega_max]``) and ``rotor_commands (n, 4)`` (the recorded speed commands; ``None``:
    the signed speeds the control needs) serve the rotor metrics.

    Returns a dict with the keys of :data:`METRIC_KEYS`: scalars as ``float``, per-axis or
    per-channel vectors as lists of ``float``, ``recovery`` as a list of dicts
    ``{"channel", "onset", "recovery_time"}`` sorted by onset.
    """
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or len(tt) == 0:
        raise ParameterError(f"metrics: t must be a non-empty 1-D array, got shape {tt.shape}")
    n = len(tt)
    x = _array("state", state, (12,))
    r = _array("reference", reference, (12,))
    u = _array("control", control, (4,))
    for name, arr in (("state", x), ("reference", r), ("control", u)):
        if len(arr) != n:
            raise ParameterError(f"metrics: {name} has {len(arr)} rows but t has {n} samples")
    if not isinstance(params, QuadParams):
        raise ParameterError("metrics: params must be a QuadParams")
    for name, value in (("final_window", final_window), ("recovery_band", recovery_band), ("transient", transient)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise ParameterError(f"metrics: {name} must be a finite number, got {value!r}")
    if recovery_band < 0 or final_window < 0:
        raise ParameterError("metrics: recovery_band and final_window must be >= 0")
    if not np.all(np.isfinite(tt)):
        raise ParameterError("metrics: t must be finite")
    h = float(tt[1] - tt[0]) if n >= 2 else 0.0
    if n >= 2 and not h > 0.0:
        raise ParameterError(f"metrics: t must be increasing, got t[1] - t[0] = {h!r}")
    events = _onset_list(onsets)

    e = r - x
    ep, ea = e[:, 0:3], e[:, 3:6]
    pos_norm = np.sqrt(np.sum(ep * ep, axis=1))
    att_norm = np.sqrt(np.sum(ea * ea, axis=1))
    after = tt >= transient
    final = tt >= tt[-1] - final_window

    layout = "+" if actuators is None else actuators.layout
    omega_min = 0.0 if actuators is None else actuators.omega_min
    omega_max = params.omega_max if actuators is None else actuators.omega_max
    w = rotor_squared_speeds(u, params, x, layout)
    w_max = omega_max**2
    negative = np.any(w < 0.0, axis=1)
    over = np.any(w > w_max, axis=1)
    under = np.any(w < omega_min**2, axis=1)
    feasible_w = w[w >= 0.0]
    if rotor_commands is None:
        commands = np.sign(w) * np.sqrt(np.abs(w))
    else:
        commands = _array("rotor_commands", rotor_commands, (4,))
        if len(commands) != n:
            raise ParameterError(f"metrics: rotor_commands has {len(commands)} rows but t has {n} samples")

    m: dict[str, Any] = {
        "pos_rms": _rms_cols(ep),
        "pos_rms_total": _rms_total(ep),
        "pos_max": _max_cols(ep),
        "pos_max_total": _max_total(ep),
        "att_rms": _rms_cols(ea),
        "att_rms_total": _rms_total(ea),
        "att_max": _max_cols(ea),
        "att_max_total": _max_total(ea),
        "pos_rms_after_transient": _rms_cols(ep[after]),
        "pos_rms_after_transient_total": _rms_total(ep[after]),
        "pos_max_after_transient": _max_cols(ep[after]),
        "pos_max_after_transient_total": _max_total(ep[after]),
        "att_rms_after_transient": _rms_cols(ea[after]),
        "att_rms_after_transient_total": _rms_total(ea[after]),
        "att_max_after_transient": _max_cols(ea[after]),
        "att_max_after_transient_total": _max_total(ea[after]),
        "pos_iae": _floats(np.sum(np.abs(ep), axis=0) * h),
        "pos_ise": _floats(np.sum(ep * ep, axis=0) * h),
        "att_iae": _floats(np.sum(np.abs(ea), axis=0) * h),
        "att_ise": _floats(np.sum(ea * ea, axis=0) * h),
        "steady_state_pos": _rms_cols(ep[final]),
        "steady_state_pos_total": _rms_total(ep[final]),
        "steady_state_att": _rms_cols(ea[final]),
        "steady_state_att_total": _rms_total(ea[final]),
        "final_pos_error": float(pos_norm[-1]),
        "final_att_error": float(att_norm[-1]),
        "recovery": _recovery(tt, pos_norm, events, float(recovery_band)),
        "control_effort": _floats(np.sum(u * u, axis=0) * h),
        "chattering": _floats(np.sum(np.abs(np.diff(u, axis=0)), axis=0)),
        "rotor_speed_max": float(np.sqrt(np.max(feasible_w))) if feasible_w.size else math.nan,
        "rotor_infeasible_share": float(np.mean(negative | over | under)),
        "rotor_negative_share": float(np.mean(negative)),
        "rotor_over_limit_share": float(np.mean(over)),
        "rotor_at_min_share": _floats(np.mean(commands <= omega_min + AT_LIMIT_TOLERANCE * omega_max, axis=0)),
        "rotor_at_max_share": _floats(np.mean(commands >= omega_max - AT_LIMIT_TOLERANCE * omega_max, axis=0)),
    }
    return m
