"""Vehicles: a quadrotor's rigid body and rotor coefficients (:class:`QuadParams`) with its
rotors' limits and motors (:class:`Actuators`), and the presets quadctl ships.

The presets live in the Rust core (``quadctl_core::vehicle``, so that firmware built from the
core has them too) and are read from it here; ``docs/vehicles.md`` gives the source of every
number. Build your own with ``Vehicle("mine", QuadParams(...), Actuators(...))``.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, fields

from .. import _core
from ..errors import ParameterError
from .config import params_config
from .controller_options import check_option_types
from .params import Gains, QuadParams, check_real, check_with_the_core

__all__ = ["Actuators", "Vehicle", "LAYOUTS", "vehicle", "vehicles"]

LAYOUTS: tuple[str, ...] = _core.LAYOUTS
"""Rotor layouts (the core's ``Layout::ALL``): ``"+"`` rotors on the body axes (the paper's
eq. 1), ``"x"`` between them."""


@dataclass(frozen=True)
class Actuators:
    """Four rotors with speed limits and first-order motors.

    Each rotor makes thrust ``b w^2`` and yaw torque ``kappa w^2`` (the vehicle's
    :class:`QuadParams` ``b``, ``kappa``, arm ``d``); its speed ``w`` (rad/s) follows the
    command through ``w_dot = (w_cmd - w) / motor_tau`` (``motor_tau = 0``: at once) and stays in
    ``[omega_min, omega_max]``. ``layout`` places the rotors (:data:`LAYOUTS`).
    """

    omega_max: float
    omega_min: float = 0.0
    motor_tau: float = 0.0
    layout: str = "+"

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``Actuators::validate``)."""
        for name in ("omega_max", "omega_min", "motor_tau"):
            object.__setattr__(self, name, check_real("Actuators", name, getattr(self, name)))
        if not isinstance(self.layout, str):
            raise ParameterError(
                f"Actuators.layout must be one of {', '.join(map(repr, LAYOUTS))}, got {self.layout!r}",
                "Actuators.layout",
            )
        check_with_the_core("Actuators", "actuators", _core.validate_actuators, self.as_dict())

    def as_dict(self) -> dict[str, object]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Vehicle:
    """A quadrotor: ``params`` (mass, inertia, arm, rotor coefficients) and ``actuators``
    (rotor limits and motors; ``None`` for the paper's ideal actuation, where ``T`` and ``tau``
    are applied exactly)."""

    name: str
    params: QuadParams
    actuators: Actuators | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("Vehicle.name must be a non-empty string")
        if not isinstance(self.params, QuadParams):
            raise ParameterError(f"Vehicle.params must be a QuadParams, got {type(self.params).__name__}")
        if self.actuators is not None and not isinstance(self.actuators, Actuators):
            raise ParameterError(f"Vehicle.actuators must be an Actuators or None, got {type(self.actuators).__name__}")

    def gains(
        self,
        controller: str = "rbfnn-intsmc",
        rate_hz: float = 500.0,
        output: str = "thrust-torques",
        attitude_loop: str | None = None,
    ) -> Gains:
        """The gains of ``controller`` for this vehicle at ``rate_hz`` by the gain rule of
        ``docs/controllers.md``: from the mass, inertia, rotor authority, motor time constant
        and the control rate (the paper's gains for a vehicle without actuators). ``output``
        and ``attitude_loop`` are the controller's options (:class:`~quadctl.ControllerOptions`):
        flown on an onboard attitude-setpoint loop, the proposed controller's adaptation follows
        that loop."""
        rate_hz = check_real("", "rate_hz", rate_hz)  # its range is the core's (check_rate)
        check_option_types("", output, attitude_loop)
        act = None if self.actuators is None else self.actuators.as_dict()
        raw = _core.vehicle_gains(controller, params_config(self.params), act, rate_hz, output, attitude_loop)
        raw["centers"] = tuple(raw["centers"])
        return Gains(**raw)

    @property
    def hover_speed(self) -> float:
        """Rotor speed that holds the vehicle's weight, ``sqrt(m g / 4 b)`` (rad/s)."""
        p = self.params
        return math.sqrt(p.m * p.g / (4.0 * p.b))

    @property
    def thrust_to_weight(self) -> float:
        """Largest total thrust over weight, ``4 b omega_max^2 / (m g)`` (inf without limits)."""
        if self.actuators is None:
            return math.inf
        p = self.params
        return 4.0 * p.b * self.actuators.omega_max**2 / (p.m * p.g)


def _presets() -> dict[str, Vehicle]:
    out = {}
    for raw in _core.vehicle_presets():
        act = raw["actuators"]
        out[raw["name"]] = Vehicle(
            name=raw["name"],
            params=QuadParams(**raw["params"]),
            actuators=None if act is None else Actuators(**act),
        )
    return out


_PRESETS = _presets()


def vehicles() -> tuple[str, ...]:
    """The names of the vehicle presets (the core's ``vehicle::NAMES``, ``docs/vehicles.md``)."""
    return _core.VEHICLES


def vehicle(name: str) -> Vehicle:
    """The vehicle preset called ``name`` (one of :func:`vehicles`: ``paper``, ``crazyflie``,
    ``hummingbird``, ``px4-sih``, ``x500``), or ``name`` itself if it is a :class:`Vehicle`.
    The core checks the name (``vehicle::named``); its error lists the presets."""
    if isinstance(name, Vehicle):
        return name
    if not isinstance(name, str):
        raise ParameterError(f"vehicle must be a preset name or a Vehicle, got {type(name).__name__}", "vehicle")
    try:
        _core.vehicle_preset(name)
    except ParameterError as exc:
        hint = difflib.get_close_matches(name, vehicles(), n=1)
        if not hint:
            raise
        raise ParameterError(f"{exc}; did you mean {hint[0]!r}?", exc.field) from None
    return _PRESETS[name]
