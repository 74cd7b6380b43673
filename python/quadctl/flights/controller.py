"""A controller of the Rust core for users who run their own loop (a flight computer, a
co-simulation, another simulator)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from ..errors import ParameterError
from ..model.config import gains_config, params_config
from ..model.controller_options import check_option_types
from ..model.labels import check_controller
from ..model.params import Gains, QuadParams, check_real
from ..model.vehicles import Vehicle
from ..model.vehicles import vehicle as preset

__all__ = ["Controller"]


class Controller:
    """``Controller(name, vehicle=None, params=None, gains=None, rate_hz=None)``.

    ``update(t, state, setpoint) -> ndarray (4,)`` runs one control period of ``1 / rate_hz``
    seconds: ``state`` is the 12-state ``[x, y, z, phi, theta, psi, xd, yd, zd, phid, thetad,
    psid]``, ``setpoint`` the 12-vector ``[xi_r, xi_r_d, xi_r_dd, psi_r, psi_r_d, psi_r_dd]``
    (build it with :func:`quadctl.setpoint`; it is *not* a row of ``SimResult.reference``), the
    output ``[T, tau1, tau2, tau3]`` (N, N m). Call it exactly once per period: its internal
    states (network weights, integrals, command filter) advance with every call.

    Every update is checked: a NaN or infinite ``t``, state or setpoint component raises
    :class:`~quadctl.ParameterError` (a ``ValueError``) naming it, e.g. ``"state[3] (phi) is
    nan"``, and so does an update that would return a non-finite output or leave a non-finite
    weight, integral or filter state; either way the controller is left exactly as it was, so
    skipping a bad sample is safe. ``update(t, state, setpoint, out=u)`` writes the output into
    ``u`` (a writeable float64 array of 4) and returns it instead of a new array: a loop that
    allocates nothing per period (a refused update leaves ``u`` as it was; a wrong ``u`` is
    refused before the update runs). Without ``out=`` each result is an array of its own,
    never written again while anything references it; an array the caller has dropped is
    handed out again for a later result instead of a new one being made (the controller keeps
    the last two; in CPython, whose reference counts say when nobody else holds one).
    ``reference=`` is the deprecated old name of ``setpoint=``. ``reset()`` returns it to its
    initial state; ``diagnostics()`` reports the last accepted update.

    ``vehicle`` (a :class:`~quadctl.Vehicle` or a preset name, default ``"paper"``) supplies the
    mass, inertia and rotor data; ``params=`` overrides them. ``rate_hz`` defaults to 500 Hz for
    a vehicle with rotors (the Crazyflie's attitude-loop rate) and 1000 Hz for the paper's ideal
    plant; ``gains`` to the gain rule's for the vehicle (:meth:`quadctl.Vehicle.gains`; the
    paper's gains on the paper's vehicle). On a vehicle with rotors the controller allocates its
    command to them: ``update`` returns a ``[T, tau]`` the rotors can make and
    ``diagnostics()["rotor_commands"]`` holds the rotor speed commands (rad/s).

    ``output`` says what ``update`` returns (docs/controllers.md, "Outputs and loop rates"):
    ``"thrust-torques"`` (the default) ``[T, tau1, tau2, tau3]``; ``"thrust-attitude"``
    ``[T, phi_r, theta_r, psi_r]`` (N, rad), the position law alone with the filtered attitude
    reference it would hand its attitude law, for a vehicle whose attitude loop is its own;
    ``"thrust-rates"`` ``[T, p_r, q_r, r_r]`` (N, rad/s), the position law and the attitude
    law's outer loop, its rate reference as body rates (not offered by ``bs-nlhinf`` and
    ``intbs-nlhinf``, whose attitude law is a single loop). ``outer_rate_hz`` runs the position
    law at that rate (it must divide ``rate_hz``; default: ``rate_hz``), the attitude law at
    ``rate_hz``. ``attitude_loop="se3"`` adds the vehicle's side: the SE3 attitude loop that
    turns the attitude or rate output into ``[T, tau]`` (allocated to the rotors), which
    ``update`` then returns, the loop's input in ``setpoint()``.
    """

    __slots__ = (
        "name",
        "vehicle",
        "params",
        "gains",
        "rate_hz",
        "output",
        "outer_rate_hz",
        "attitude_loop",
        "_core",
        "update",
        "reset",
        "diagnostics",
        "setpoint",
    )

    def __init__(
        self,
        name: str = "rbfnn-intsmc",
        vehicle: Vehicle | str | None = None,
        params: QuadParams | None = None,
        gains: Gains | None = None,
        rate_hz: float | None = None,
        output: str = "thrust-torques",
        outer_rate_hz: float | None = None,
        attitude_loop: str | None = None,
    ) -> None:
        self.name = check_controller(name)
        self.vehicle = preset("paper" if vehicle is None else vehicle)
        self.params = self.vehicle.params if params is None else params
        if not isinstance(self.params, QuadParams):
            raise ParameterError(f"params must be a QuadParams, got {type(self.params).__name__}")
        if rate_hz is None:
            rate_hz = 1000.0 if self.vehicle.actuators is None else 500.0
        self.rate_hz = check_real("", "rate_hz", rate_hz)  # its range is the core's
        check_option_types("", output, attitude_loop)
        if gains is None:
            vehicle = Vehicle(self.vehicle.name, self.params, self.vehicle.actuators)
            gains = vehicle.gains(self.name, self.rate_hz, output, attitude_loop)
        self.gains = gains
        if not isinstance(self.gains, Gains):
            raise ParameterError(f"gains must be a Gains, got {type(self.gains).__name__}")
        actuators = None if self.vehicle.actuators is None else self.vehicle.actuators.as_dict()
        if outer_rate_hz is not None:
            outer_rate_hz = check_real("", "outer_rate_hz", outer_rate_hz)  # its range is the core's
        self._core = _core.Controller(
            self.name,
            params_config(self.params),
            gains_config(self.gains),
            self.rate_hz,
            actuators,
            output,
            outer_rate_hz,
            attitude_loop,
        )
        self.output = self._core.output
        self.outer_rate_hz = self._core.outer_rate_hz
        self.attitude_loop = self._core.attitude_loop
        self.setpoint = self._core.setpoint
        # Bound methods of the core object: no Python frame between the caller and Rust.
        self.update = self._core.update
        self.reset = self._core.reset
        self.diagnostics = self._core.diagnostics

    def __call__(self, t: float, state: Any, setpoint: Any) -> np.ndarray:
        return self.update(t, state, setpoint)

    def __repr__(self) -> str:
        extra = "" if self.output == "thrust-torques" else f", output={self.output!r}"
        if self.outer_rate_hz != self.rate_hz:
            extra += f", outer_rate_hz={self.outer_rate_hz:g}"
        if self.attitude_loop is not None:
            extra += f", attitude_loop={self.attitude_loop!r}"
        return f"Controller({self.name!r}, vehicle={self.vehicle.name!r}, rate_hz={self.rate_hz:g}{extra})"
