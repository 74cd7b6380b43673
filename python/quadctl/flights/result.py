"""The result of one flight: arrays, status and metrics, the same fields from every backend."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model.scenario import Scenario
from ..model.trajectories import sample_reference
from .record import result_dataframe, result_from_dataframe

__all__ = ["SimResult", "result_from_core", "result_from_raw", "decimate"]


@dataclass
class SimResult:
    """One flight.

    Arrays (one row per recorded sample, ``n`` rows):
      ``t (n,)`` s; ``state (n, 12)`` in :data:`STATE_LABELS` order; ``reference (n, 12)`` in the
      same layout ``[xi_r, eta_r, xi_r_d, eta_r_d]`` with the (filtered) attitude references the
      controller used, so that ``reference - state`` is the tracking error; ``control (n, 4)``
      ``[T, tau1, tau2, tau3]`` (N, N m) applied from that sample on.
    ``diagnostics``: ``f_hat (n, 3)`` the network's estimate of ``f`` (eq. 17), ``w_norm (n,)``
    the Frobenius norm of the weights, ``attitude_command (n, 2)`` the unfiltered ``phi_r,
    theta_r`` of eq. (25), ``eta_r_dd (n, 3)``, ``flags (n,)`` the clamp bits (``FLAG_*``).
    ``rotor_commands (n, 4)`` and ``rotor_speeds (n, 4)`` (rad/s): the rotors' speed commands
    and speeds on a vehicle with :class:`~quadctl.Actuators`; on the ideal plant both hold the
    speeds that ``control`` needs at the vehicle's attitude, negative where its squared speed is
    negative (no real rotor makes it).
    ``status`` is ``"completed"``; ``"diverged"`` (the state left the flight envelope, or the
    control became non-finite); ``"faulted"`` (the controller's input became non-finite, or its
    update would have left a non-finite internal state); ``"failed"`` (a controller written in
    Python raised, or returned something other than 4 finite numbers: docs/own-controller.md);
    in a batch also ``"invalid"`` (the configuration or a drawn value was rejected; nothing
    flew) or ``"error"`` (a failure inside the core). ``t_end`` is the time of the last recorded
    sample; ``message`` says why a flight stopped early. ``metrics`` are computed over the
    full-rate flight (see docs/metrics.md).

    ``reference`` has the state's layout; what :meth:`quadctl.Controller.update` takes is a
    *setpoint* ``[xi_r, xi_r_d, xi_r_dd, psi_r, psi_r_d, psi_r_dd]``: :meth:`setpoint` gives the
    one of row ``k``, :attr:`setpoints` those of every row.
    """

    scenario: Scenario
    controller: str
    backend: str
    t: np.ndarray
    state: np.ndarray
    reference: np.ndarray
    control: np.ndarray
    diagnostics: dict[str, np.ndarray]
    status: str
    t_end: float
    message: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    rotor_commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    rotor_speeds: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    def setpoint(self, k: int) -> np.ndarray:
        """The controller setpoint ``(12,)`` of row ``k``: the scenario's trajectory sampled at
        ``t[k]``, bit for bit what the flight's controller was given."""
        return sample_reference(self.scenario.trajectory, float(self.t[k]))

    @property
    def setpoints(self) -> np.ndarray:
        """The controller setpoints ``(n, 12)`` of every row (see :meth:`setpoint`)."""
        return sample_reference(self.scenario.trajectory, self.t).reshape(len(self.t), 12)

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``reference - state`` (n, 12), the paper's sign convention (eq. 13)."""
        return self.reference - self.state

    @property
    def position_error(self) -> np.ndarray:
        return self.error[:, 0:3]

    @property
    def attitude_error(self) -> np.ndarray:
        return self.error[:, 3:6]

    def to_dataframe(self) -> Any:
        """A ``pandas.DataFrame`` with one row per sample and one column per component
        (``t``, ``x`` ... ``psid``, ``x_r`` ... ``psid_r``, ``T`` ... ``tau3``, rotor arrays,
        diagnostics) and the rest of the flight in ``attrs``
        (:func:`~quadctl.flights.record.result_dataframe`); :meth:`from_dataframe` turns it
        back. Needs pandas (``pip install "quadctl[pandas]"``)."""
        return result_dataframe(self)

    @classmethod
    def from_dataframe(cls, frame: Any) -> SimResult:
        """The result a frame of :meth:`to_dataframe` holds, bit for bit
        (:func:`~quadctl.flights.record.result_from_dataframe`)."""
        return result_from_dataframe(cls, frame)

    def __repr__(self) -> str:
        return (
            f"SimResult(scenario={self.scenario.name!r}, controller={self.controller!r}, backend={self.backend!r}, "
            f"status={self.status!r}, samples={len(self.t)}, t_end={self.t_end:g})"
        )


_DIAGNOSTICS = ("f_hat", "w_norm", "attitude_command", "eta_r_dd", "flags", "noise")
_ROTORS = ("rotor_commands", "rotor_speeds")


def result_from_core(scenario: Scenario, controller: str, raw: dict[str, Any]) -> SimResult:
    """A :class:`SimResult` from the dictionary ``_core.simulate`` returns (arrays may be absent)."""
    if "t" not in raw:
        raw = dict(raw, **_empty_arrays())
    return result_from_raw(scenario, controller, "rust", raw)


def result_from_raw(scenario: Scenario, controller: str, backend: str, raw: dict[str, Any]) -> SimResult:
    """A :class:`SimResult` from the arrays of a flight of either backend."""
    return SimResult(
        scenario=scenario,
        controller=controller,
        backend=backend,
        t=raw["t"],
        state=raw["state"],
        reference=raw["reference"],
        control=raw["control"],
        diagnostics={k: raw[k] for k in _DIAGNOSTICS},
        rotor_commands=raw["rotor_commands"],
        rotor_speeds=raw["rotor_speeds"],
        status=raw["status"],
        t_end=float(raw["t_end"]),
        message=raw["message"],
        metrics=raw.get("metrics", {}),
    )


_WIDTHS = {"t": 0, "state": 12, "reference": 12, "control": 4, "f_hat": 3, "w_norm": 0}
_WIDTHS.update({"attitude_command": 2, "eta_r_dd": 3, "flags": 0, "noise": 6})
_WIDTHS.update({"rotor_commands": 4, "rotor_speeds": 4})


def _empty_arrays() -> dict[str, np.ndarray]:
    out = {}
    for key, width in _WIDTHS.items():
        dtype = np.uint8 if key == "flags" else np.float64
        out[key] = np.zeros((0, width) if width else (0,), dtype=dtype)
    return out


def decimate(raw: dict[str, Any], every: int | None) -> dict[str, Any]:
    if every is None:
        return dict(raw, **_empty_arrays())
    return {k: (v[::every] if k in _WIDTHS else v) for k, v in raw.items()}
