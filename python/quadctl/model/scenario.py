"""Scenarios: everything a flight needs except the controller's name.

A :class:`Scenario` bundles the vehicle (:class:`QuadParams`), the gains, the reference
trajectory, the initial state, the disturbances, the model uncertainty, the noise, the control
rate and the duration. It is immutable; :meth:`Scenario.replace` derives a modified copy.
The paper's examples ship as TOML files (see ``docs/scenarios.md``) and are loaded with
:func:`quadctl.scenario`.

Each dataclass checks the types of its fields here and asks the Rust core for every range and
every rule across fields (``quadctl._core.validate_*``, the ``validate`` functions that Rust
programs and the C ABI go through too); the error names the field as it is written here
(``Disturbances.onset[x]``, ``Scenario.disturbances.onset[x]``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Union

from .. import _core
from ..errors import ParameterError
from .config import flight_config, sensors_config, trajectory_config, wind_config
from .controller_options import ControllerOptions
from .gain_rule import GainRule, gains_preset
from .onboard import SensorSuite
from .params import Gains, QuadParams, check_real, check_with_the_core
from .piecewise import MinimumSnap, SampledTrajectory
from .vehicles import Actuators, Vehicle
from .vehicles import vehicle as preset

__all__ = [
    "Axis",
    "Harmonic",
    "Waypoints",
    "Trajectory",
    "TRAJECTORY_TYPES",
    "MinimumSnap",
    "SampledTrajectory",
    "Disturbances",
    "Noise",
    "Wind",
    "Sensors",
    "Scenario",
    "control_periods",
]


def control_periods(duration: float, rate_hz: float) -> int:
    """``N = round(duration * rate_hz)``, halves rounded away from zero as the core's
    ``libm::round`` does (``duration = 0.0025`` at 1 kHz: 3 periods, 4 samples); Python's own
    ``round`` would round 2.5 to 2. Products beyond 2^62 give 2^62."""
    x = duration * rate_hz
    if not x < 2.0**62:
        return 2**62
    whole = math.floor(x)
    return int(whole) + (1 if x - whole >= 0.5 else 0)


def _vector(owner: str, name: str, value: object, n: int) -> tuple[float, ...]:
    """``value`` as ``n`` floats (the fixed-size array the core reads): its type and length."""
    field = f"{owner}.{name}"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ParameterError(f"{field} must be a sequence of {n} numbers", field)
    out = tuple(check_real(owner, name, v) for v in value)  # type: ignore[union-attr]
    if len(out) != n:
        raise ParameterError(f"{field} must have {n} values, got {len(out)}", field)
    return out


@dataclass(frozen=True)
class Axis:
    """One coordinate of a :class:`Harmonic` trajectory: ``offset + rate t + a cos(w t) + b sin(w t)``."""

    offset: float = 0.0
    rate: float = 0.0
    a: float = 0.0
    b: float = 0.0

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``Axis::validate``)."""
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, check_real("Axis", f.name, getattr(self, f.name)))
        check_with_the_core("Axis", "axis", _core.validate_axis, list(self.as_tuple()))

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.offset, self.rate, self.a, self.b)


@dataclass(frozen=True)
class Harmonic:
    """A smooth reference whose x, y, z and psi are each an :class:`Axis` at angular rate ``omega`` (rad/s).

    Example 4.1's circle and Example 4.3's helix are of this kind (docs/algorithm.md, section 10).
    """

    omega: float
    x: Axis = field(default_factory=Axis)
    y: Axis = field(default_factory=Axis)
    z: Axis = field(default_factory=Axis)
    psi: Axis = field(default_factory=Axis)
    kind: str = field(default="harmonic", init=False)

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``Harmonic::validate``)."""
        object.__setattr__(self, "omega", check_real("Harmonic", "omega", self.omega))
        for name in ("x", "y", "z", "psi"):
            if not isinstance(getattr(self, name), Axis):
                raise ParameterError(f"Harmonic.{name} must be an Axis")
        check_with_the_core("Harmonic", "trajectory", _core.validate_trajectory, trajectory_config(self))


@dataclass(frozen=True)
class Waypoints:
    """Straight segments between points ``(x, y, z, psi)``, each flown rest-to-rest with the
    quintic time law ``10u^3 - 15u^4 + 6u^5`` over its duration (s). Example 4.2's path."""

    points: tuple[tuple[float, float, float, float], ...]
    durations: tuple[float, ...]
    kind: str = field(default="waypoints", init=False)

    MAX_SEGMENTS = _core.MAX_SEGMENTS

    def __post_init__(self) -> None:
        """Types here; the counts and ranges are the core's (``Waypoints::new``)."""
        for name in ("points", "durations"):
            if isinstance(getattr(self, name), (str, bytes)) or not hasattr(getattr(self, name), "__iter__"):
                raise ParameterError(f"Waypoints.{name} must be a sequence", f"Waypoints.{name}")
        pts = tuple(_vector("Waypoints", f"points[{i}]", p, 4) for i, p in enumerate(self.points))
        durs = tuple(check_real("Waypoints", f"durations[{i}]", d) for i, d in enumerate(self.durations))
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "durations", durs)
        check_with_the_core("Waypoints", "trajectory", _core.validate_trajectory, trajectory_config(self))


Trajectory = Union[Harmonic, Waypoints, MinimumSnap, SampledTrajectory]  # noqa: UP007 - a runtime alias must work on Python 3.10 too
TRAJECTORY_TYPES = (Harmonic, Waypoints, MinimumSnap, SampledTrajectory)
"""Every kind of reference a scenario may fly."""


@dataclass(frozen=True)
class Disturbances:
    """Step disturbances on the six channels of :data:`CHANNELS`: channel ``c`` is
    ``magnitude[c]`` (N or N m) from ``onset[c]`` (s) on, zero before (Example 4.1)."""

    magnitude: tuple[float, ...] = (0.0,) * 6
    onset: tuple[float, ...] = (0.0,) * 6

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``Disturbances::validate``), and so is the
        rule that a step starts within the flight (``Scenario``)."""
        object.__setattr__(self, "magnitude", _vector("Disturbances", "magnitude", self.magnitude, 6))
        object.__setattr__(self, "onset", _vector("Disturbances", "onset", self.onset, 6))
        config = {"magnitude": list(self.magnitude), "onset": list(self.onset)}
        check_with_the_core("Disturbances", "disturbances", _core.validate_disturbances, config)

    @classmethod
    def none(cls) -> Disturbances:
        return cls()


@dataclass(frozen=True)
class Noise:
    """Zero-mean Gaussian noise added to the six disturbance channels, drawn once per control
    period from the counter-based generator of docs/algorithm.md section 7; ``sd`` in N / N m."""

    sd: tuple[float, ...] = (1.0,) * 6
    seed: int = 0

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``NoiseConfig::validate``)."""
        object.__setattr__(self, "sd", _vector("Noise", "sd", self.sd, 6))
        _seed("Noise", self.seed)
        check_with_the_core("Noise", "noise", _core.validate_noise, {"sd": list(self.sd), "seed": self.seed})


def _seed(owner: str, seed: object) -> int:
    """``seed`` as the core's 64-bit unsigned seed: an integer in ``[0, 2^64)``."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ParameterError(f"{owner}.seed must be an integer, got {type(seed).__name__}", f"{owner}.seed")
    if not 0 <= seed < 2**64:
        raise ParameterError(f"{owner}.seed must be in [0, 2^64), got {seed}", f"{owner}.seed")
    return seed


@dataclass(frozen=True)
class Wind:
    """Wind (m/s, earth frame): ``mean`` plus gusts, a first-order Gauss-Markov process per axis
    with standard deviation ``gust_sd`` and correlation time ``gust_time`` (s), drawn from the
    counter-based generator with ``seed`` (docs/algorithm.md section 7). The wind acts through
    the scenario's ``drag``: the force is ``-drag * (velocity - wind)``."""

    mean: tuple[float, ...] = (0.0, 0.0, 0.0)
    gust_sd: tuple[float, ...] = (0.0, 0.0, 0.0)
    gust_time: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``Wind::validate``)."""
        object.__setattr__(self, "mean", _vector("Wind", "mean", self.mean, 3))
        object.__setattr__(self, "gust_sd", _vector("Wind", "gust_sd", self.gust_sd, 3))
        object.__setattr__(self, "gust_time", check_real("Wind", "gust_time", self.gust_time))
        _seed("Wind", self.seed)
        check_with_the_core("Wind", "wind", _core.validate_wind, wind_config(self))


@dataclass(frozen=True)
class Sensors:
    """What the controller sees: the state plus zero-mean Gaussian noise with standard deviation
    ``noise_sd`` per state component (12, the state's units; ``None`` for none), drawn with
    ``seed``; with ``delay`` the state of the previous control period (docs/algorithm.md 7)."""

    noise_sd: tuple[float, ...] | None = None
    seed: int = 0
    delay: bool = False

    def __post_init__(self) -> None:
        """Types here; the ranges are the core's (``Sensors::validate``)."""
        if self.noise_sd is not None:
            object.__setattr__(self, "noise_sd", _vector("Sensors", "noise_sd", self.noise_sd, 12))
        _seed("Sensors", self.seed)
        if not isinstance(self.delay, bool):
            raise ParameterError("Sensors.delay must be true or false")
        check_with_the_core("Sensors", "sensors", _core.validate_sensors, sensors_config(self))


@dataclass(frozen=True)
class Scenario:
    """A complete flight description (all SI units).

    ``initial_state`` is the 12-state ``[x, y, z, phi, theta, psi, xd, yd, zd, phid, thetad, psid]``.
    ``uncertainty`` switches the model uncertainty ``Delta_i = xi_i + xi_d_i + sin t`` of eq. (12).
    The controller runs at ``rate_hz`` with zero-order hold; the plant is integrated by RK4 with
    ``substeps`` steps per control period; the flight lasts ``duration`` seconds.

    The vehicle: ``params`` (what the controller is told, too) and ``actuators`` (rotor limits
    and motors; ``None``: the paper's ideal actuation, ``T`` and ``tau`` applied exactly),
    named ``vehicle_name``; ``payload`` (kg) is carried on top of ``params.m`` without the
    controller knowing. The air: linear ``drag`` (N s/m per earth axis) and ``wind``. What the
    controller sees: ``sensors`` (``None``: the exact state). What an estimator would read:
    ``sensor_suite``, the onboard IMU and position sensor (``None``: none; they do not change
    what the controller sees; docs/estimation.md). What the controller hands the vehicle and
    how fast its loops run: ``controller_options`` (a :class:`~quadctl.ControllerOptions`:
    ``output``, ``outer_rate_hz``, ``attitude_loop``; ``None``: the paper's loop, ``[T, tau]``
    at ``rate_hz``). ``replace(vehicle=...)`` sets
    ``params``, ``actuators`` and ``vehicle_name`` from a :class:`~quadctl.Vehicle` or preset name.

    The gains: a :class:`~quadctl.GainRule` (the default: each controller flies the gain rule's
    gains for the vehicle at ``rate_hz``, :meth:`quadctl.Vehicle.gains`, which are the paper's
    on the paper's ideal vehicle) or a :class:`~quadctl.Gains` flown as it is by every
    controller (``Gains()``: the paper's). ``"paper"`` and ``"rule"`` name the two.
    :meth:`gains_for` gives the gains a controller flies.
    """

    name: str
    trajectory: Trajectory
    initial_state: tuple[float, ...]
    duration: float
    params: QuadParams = field(default_factory=QuadParams)
    gains: Gains | GainRule = field(default_factory=GainRule)
    disturbances: Disturbances = field(default_factory=Disturbances)
    uncertainty: bool = True
    noise: Noise | None = None
    rate_hz: float = 1000.0
    substeps: int = 1
    description: str = ""
    vehicle_name: str = "paper"
    actuators: Actuators | None = None
    payload: float = 0.0
    drag: tuple[float, ...] = (0.0, 0.0, 0.0)
    wind: Wind | None = None
    sensors: Sensors | None = None
    sensor_suite: SensorSuite | None = None
    controller_options: ControllerOptions | None = None

    MAX_SAMPLES = _core.MAX_STEPS
    """Most control periods a flight may have (the core's ``MAX_STEPS``)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ParameterError("Scenario.name must be a string")
        if not isinstance(self.trajectory, TRAJECTORY_TYPES):
            raise ParameterError(
                "Scenario.trajectory must be a Harmonic, a Waypoints, a MinimumSnap or a SampledTrajectory trajectory"
            )
        object.__setattr__(self, "initial_state", _vector("Scenario", "initial_state", self.initial_state, 12))
        object.__setattr__(self, "duration", check_real("Scenario", "duration", self.duration))
        object.__setattr__(self, "rate_hz", check_real("Scenario", "rate_hz", self.rate_hz))
        if not isinstance(self.params, QuadParams):
            raise ParameterError("Scenario.params must be a QuadParams")
        if isinstance(self.gains, str):
            object.__setattr__(self, "gains", gains_preset(self.gains))
        if not isinstance(self.gains, (Gains, GainRule)):
            gains_preset(self.gains)  # raises, naming what is allowed
        if not isinstance(self.disturbances, Disturbances):
            raise ParameterError("Scenario.disturbances must be a Disturbances")
        if self.noise is not None and not isinstance(self.noise, Noise):
            raise ParameterError("Scenario.noise must be a Noise or None")
        if not isinstance(self.uncertainty, bool):
            raise ParameterError("Scenario.uncertainty must be true or false")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int):
            raise ParameterError(
                f"Scenario.substeps must be an integer in [1, {_core.MAX_SUBSTEPS}], got {self.substeps!r}",
                "Scenario.substeps",
            )
        if not isinstance(self.vehicle_name, str):
            raise ParameterError("Scenario.vehicle_name must be a string")
        if self.actuators is not None and not isinstance(self.actuators, Actuators):
            raise ParameterError("Scenario.actuators must be an Actuators or None")
        object.__setattr__(self, "payload", check_real("Scenario", "payload", self.payload))
        object.__setattr__(self, "drag", _vector("Scenario", "drag", self.drag, 3))
        if self.wind is not None and not isinstance(self.wind, Wind):
            raise ParameterError("Scenario.wind must be a Wind or None")
        if self.sensors is not None and not isinstance(self.sensors, Sensors):
            raise ParameterError("Scenario.sensors must be a Sensors or None")
        if self.sensor_suite is not None and not isinstance(self.sensor_suite, SensorSuite):
            raise ParameterError("Scenario.sensor_suite must be a SensorSuite or None")
        if self.controller_options is not None and not isinstance(self.controller_options, ControllerOptions):
            raise ParameterError(
                "Scenario.controller_options must be a ControllerOptions or None", "Scenario.controller_options"
            )
        self._check_with_the_core()
        self._check_the_rule()

    def _check_the_rule(self) -> None:
        """The gain rule refuses a vehicle whose rotors cannot lift it (docs/controllers.md):
        a scenario that flies the rule on one is refused here, naming ``actuators.omega_max``,
        rather than when it flies (a sweep's draw of it becomes that run's ``"invalid"`` row)."""
        if not isinstance(self.gains, GainRule) or self.actuators is None:
            return
        try:
            self.gains_for("rbfnn-intsmc")  # the rule refuses a vehicle for every controller alike
        except ParameterError as exc:
            if exc.field is None or not exc.field.startswith("actuators."):
                raise
            raise ParameterError(
                f"Scenario.{exc}: the gain rule has no gains for this vehicle; "
                "name the gains to fly it anyway (a Gains in Python, a [gains] table in a file)",
                f"Scenario.{exc.field}",
            ) from None

    def gains_for(self, controller: str) -> Gains:
        """The gains ``controller`` (a built-in name, :data:`quadctl.CONTROLLERS`) flies in
        this scenario: ``gains`` itself if it is a :class:`~quadctl.Gains`; for a
        :class:`~quadctl.GainRule`, ``vehicle.gains(controller, rate_hz)`` (with the
        scenario's ``controller_options``) and the rule's changes. Every flight, batch, sweep and
        environment builds its gains from this."""
        if isinstance(self.gains, Gains):
            return self.gains
        return self.gains.gains(self.vehicle, controller, self.rate_hz, self.controller_options)

    def _check_with_the_core(self) -> None:
        """Every range of the scenario's own fields and every rule across fields (the duration,
        the rate, the substep count and the number of control periods, the initial state inside
        the flight envelope, each acting disturbance step within the flight, payload, drag and
        the wind's need of it, motor lag against the RK4 sub-step) are the core's
        (``Flight::validate``): one check for every backend, its field reported under
        ``Scenario.``."""
        try:
            _core.validate_flight(flight_config(self))
        except ParameterError as exc:
            if exc.field is None:
                raise
            raise exc.renamed(f"Scenario.{exc.field}") from None

    @property
    def steps(self) -> int:
        """Number of control periods ``N = round(duration * rate_hz)``; a flight records ``N + 1`` samples."""
        return control_periods(self.duration, self.rate_hz)

    @property
    def period(self) -> float:
        """Control period ``h = 1 / rate_hz`` (s)."""
        return 1.0 / self.rate_hz

    @property
    def vehicle(self) -> Vehicle:
        """The vehicle flown: ``params`` and ``actuators`` under ``vehicle_name``."""
        return Vehicle(self.vehicle_name or "vehicle", self.params, self.actuators)

    def replace(self, **changes: object) -> Scenario:
        """A copy with some fields changed, e.g. ``s.replace(duration=10, uncertainty=False)``.

        ``params=`` and ``gains=`` also accept a dict of field changes, applied to the current ones
        (to a :class:`~quadctl.GainRule`'s changes if the scenario flies the rule); ``gains="paper"``
        asks for the paper's gains (``Gains()``), ``gains="rule"`` for the gain rule's
        (``GainRule()``). ``vehicle=`` (a :class:`~quadctl.Vehicle` or a preset name) sets
        ``params``, ``actuators`` and ``vehicle_name`` together; the gains stay as they are (a
        rule follows the new vehicle, named gains stay named). ``controller_options=`` also
        accepts a dict of option changes (``{"outer_rate_hz": 100}``).
        """
        if "vehicle" in changes:
            v = preset(changes.pop("vehicle"))  # type: ignore[arg-type]
            changes.setdefault("params", v.params)
            changes.setdefault("actuators", v.actuators)
            changes.setdefault("vehicle_name", v.name)
        for key in ("params", "gains"):
            if isinstance(changes.get(key), dict):
                current = getattr(self, key)
                if isinstance(current, GainRule):
                    changes[key] = current.changed(changes[key])  # type: ignore[arg-type]
                    continue
                _check_fields(type(current), changes[key])  # type: ignore[arg-type]
                changes[key] = dataclasses.replace(current, **changes[key])  # type: ignore[arg-type]
        if isinstance(changes.get("controller_options"), dict):
            current = self.controller_options or ControllerOptions()
            _check_fields(ControllerOptions, changes["controller_options"])  # type: ignore[arg-type]
            changes["controller_options"] = dataclasses.replace(current, **changes["controller_options"])  # type: ignore[arg-type]
        _check_fields(Scenario, changes)
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


def _check_fields(cls: type, changes: dict[str, object]) -> None:
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ParameterError(f"{cls.__name__} has no field {unknown[0]!r}; fields: {', '.join(sorted(names))}")
