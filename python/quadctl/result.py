"""The result of one flight: arrays, status and metrics, the same fields from every backend."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .scenario import Scenario

__all__ = [
    "SimResult",
    "STATE_LABELS",
    "CONTROL_LABELS",
    "FLAG_PHI_CLAMP",
    "FLAG_THETA_CLAMP",
    "FLAG_THRUST_FLOOR",
    "FLAG_TILT_LIMIT",
    "FLAG_THRUST_LIMIT",
    "FLAG_ATTITUDE_SATURATED",
    "FLAG_YAW_SATURATED",
]

STATE_LABELS = ("x", "y", "z", "phi", "theta", "psi", "xd", "yd", "zd", "phid", "thetad", "psid")
CONTROL_LABELS = ("T", "tau1", "tau2", "tau3")
# The bits are the core's (quadctl_core::controller::FLAGS); the reference sets the same ones.
FLAG_PHI_CLAMP: int = _core.FLAGS["PHI_CLAMP"]
"""Bit of ``diagnostics['flags']``: the arcsin argument of phi_r (eq. 25) was clamped to [-1, 1]."""
FLAG_THETA_CLAMP: int = _core.FLAGS["THETA_CLAMP"]
"""Bit of ``diagnostics['flags']``: the arcsin argument of theta_r (eq. 25) was clamped."""
FLAG_THRUST_FLOOR: int = _core.FLAGS["THRUST_FLOOR"]
"""Bit of ``diagnostics['flags']``: the commanded thrust was raised to its floor."""
FLAG_TILT_LIMIT: int = _core.FLAGS["TILT_LIMIT"]
"""Bit of ``diagnostics['flags']``: the thrust vector was held to the tilt cone (``Gains.tilt_max``)."""
FLAG_THRUST_LIMIT: int = _core.FLAGS["THRUST_LIMIT"]
"""Bit of ``diagnostics['flags']``: the thrust was clamped to what the rotors give."""
FLAG_ATTITUDE_SATURATED: int = _core.FLAGS["ATTITUDE_SATURATED"]
"""Bit of ``diagnostics['flags']``: the allocation scaled the roll and pitch moments down."""
FLAG_YAW_SATURATED: int = _core.FLAGS["YAW_SATURATED"]
"""Bit of ``diagnostics['flags']``: the allocation cut the yaw moment."""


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
        from .trajectories import sample_reference

        return sample_reference(self.scenario.trajectory, float(self.t[k]))

    @property
    def setpoints(self) -> np.ndarray:
        """The controller setpoints ``(n, 12)`` of every row (see :meth:`setpoint`)."""
        from .trajectories import sample_reference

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
        diagnostics) and the rest of the flight in ``attrs``; see :mod:`quadctl.tables`.
        :meth:`from_dataframe` turns it back. Needs pandas (``pip install "quadctl[pandas]"``)."""
        from .tables import result_dataframe

        return result_dataframe(self)

    @classmethod
    def from_dataframe(cls, frame: Any) -> SimResult:
        """The result a frame of :meth:`to_dataframe` holds, bit for bit
        (:func:`quadctl.tables.result_from_dataframe`)."""
        from .tables import result_from_dataframe

        return result_from_dataframe(frame)

    def __repr__(self) -> str:
        return (
            f"SimResult(scenario={self.scenario.name!r}, controller={self.controller!r}, backend={self.backend!r}, "
            f"status={self.status!r}, samples={len(self.t)}, t_end={self.t_end:g})"
        )
