"""Scenarios as TOML files: the paper's examples ship as package data, users write their own.

:func:`load_scenario` reads a user's file, :func:`builtin_scenario` one of the files shipped in
``quadctl/scenarios/*.toml`` (package data, read with :mod:`importlib.resources`; the build
includes every ``.toml`` file of that folder), :func:`builtin_scenarios` lists those with a
one-line description. :func:`parse_scenario` reads TOML text and :func:`scenario_to_toml`
writes a :class:`~quadctl.Scenario` back as TOML that loads to an equal scenario.

The format is described key by key in ``docs/scenarios.md``. Reading is strict: an unknown key
at any level, a missing required value, a value of the wrong type (a string or a bool where a
number goes) or an impossible value raises :class:`~quadctl.errors.ScenarioError` naming the
file and the dotted key, e.g.
``paper-4.1.toml: disturbances.x.onset = 50 must be at most the duration (40 s), got 50.0``.
This module checks only the file's structure (types, unknown keys, required keys). Every range
and every rule across fields is checked once, by the Rust core, which the dataclasses
(:class:`~quadctl.QuadParams`, :class:`~quadctl.Gains`, :mod:`quadctl.model.scenario`,
:func:`~quadctl.vehicle` for a preset's name) ask; their
:class:`~quadctl.errors.ParameterError` names the field, which is reported here as the key in
the file that the value came from.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from collections.abc import Callable, Sequence
from importlib import resources
from typing import Any, NoReturn

from ..errors import ParameterError, ScenarioError
from .controller_options import ControllerOptions
from .gain_rule import GAINS_PRESETS, GainRule
from .labels import CHANNELS, STATE_LABELS
from .onboard import ESTIMATOR_FIELDS, IMU_PRESETS, POSITION_PRESETS, Imu, OnboardEstimator, PositionSensor, SensorSuite
from .params import Gains, QuadParams
from .piecewise import MAX_CSV_BYTES, read_samples_csv
from .scenario import (
    Axis,
    Disturbances,
    Harmonic,
    MinimumSnap,
    Noise,
    SampledTrajectory,
    Scenario,
    Sensors,
    Waypoints,
    Wind,
)
from .vehicles import Actuators, vehicle

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "builtin_scenario",
    "builtin_scenarios",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario",
    "scenario_to_toml",
]

_PACKAGE_DATA_DIR = "scenarios"
_TOP_KEYS = (
    "name",
    "description",
    "duration",
    "rate_hz",
    "substeps",
    "uncertainty",
    "initial_state",
    "trajectory",
    "disturbances",
    "noise",
    "params",
    "gains",
    "vehicle",
    "air",
    "sensors",
    "controller",
)
_CONTROLLER_KEYS = ("output", "outer_rate_hz", "attitude_loop")
_VEHICLE_KEYS = ("preset", "name", "payload", "params", "actuators")
_ACTUATOR_KEYS = ("omega_min", "omega_max", "motor_tau", "layout")
_WIND_KEYS = ("mean", "gust_sd", "gust_time", "seed")
_STATE_KEYS = ("position", "attitude", "velocity", "attitude_rate")
_AXES = ("x", "y", "z", "psi")
_AXIS_KEYS = ("offset", "rate", "a", "b")
_IMU_KEYS = (
    "gyro_noise_density",
    "gyro_bias",
    "gyro_bias_walk",
    "accel_noise_density",
    "accel_bias",
    "accel_bias_walk",
)
_POSITION_NUMBERS = (
    "rate_hz",
    "latency",
    "horizontal_sd",
    "vertical_sd",
    "velocity_horizontal_sd",
    "velocity_vertical_sd",
    "attitude_sd",
    "outlier_probability",
    "outlier_magnitude",
)
_TRAJECTORY_KINDS = ("harmonic", "waypoints", "minimum-snap", "samples")
_MINIMUM_SNAP_KEYS = ("kind", "waypoints", "times", "speed", "yaw")
_SAMPLES_KEYS = ("kind", "file", "t", "position", "yaw", "smoothing", "pieces")
_MISSING = object()


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _fmt(value: object) -> str:
    """A value as it would be written in TOML, for error messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isfinite(value) and value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, list):
        text = "[" + ", ".join(_fmt(v) for v in value) + "]"
        return text if len(text) <= 60 else text[:56] + " ...]"
    return str(value)


def _type_name(value: object) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__}"


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _Table:
    """One TOML table being read: knows its dotted path, rejects unknown keys up front."""

    def __init__(self, source: str, data: object, path: str, allowed: tuple[str, ...]) -> None:
        self.source = source
        self.path = path
        if not isinstance(data, dict):
            self.fail(path, f"must be a table, got {_type_name(data)} ({_fmt(data)})")
        self.data: dict[str, Any] = data
        for key in data:
            if key not in allowed:
                hint = _close_match(key, allowed)
                did_you_mean = f"; did you mean {hint[0]!r}?" if hint else ""
                raise ScenarioError(
                    f"{source}: unknown key {self.key(key)} (allowed here: {', '.join(allowed)}){did_you_mean}"
                )

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, key: str, message: str) -> NoReturn:
        raise ScenarioError(f"{self.source}: {key} {message}")

    def fail_at(self, key: str, exc: ParameterError) -> NoReturn:
        """Report ``exc`` (about one field) at ``key``, in the words and with the separator
        the error gave its field."""
        raise ScenarioError(f"{self.source}: {key}{exc.after_field}")

    def value_error(self, name: str, value: object, message: str) -> NoReturn:
        self.fail(f"{self.key(name)} = {_fmt(value)}", message)

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: object = _MISSING, what: str = "") -> Any:
        if name in self.data:
            return self.data[name]
        if default is _MISSING:
            self.fail(self.key(name), f"is missing (required{': ' + what if what else ''})")
        return default

    def table(self, name: str, allowed: tuple[str, ...], required: bool = False) -> _Table | None:
        if name not in self.data:
            if required:
                self.fail(self.key(name), "is missing (required table)")
            return None
        return _Table(self.source, self.data[name], self.key(name), allowed)

    def number(self, name: str, default: object = _MISSING, what: str = "") -> float:
        value = self.raw(name, default, what)
        return self._as_number(self.key(name), value)

    def _as_number(self, key: str, value: object) -> float:
        if not _is_number(value):
            self.fail(f"{key} = {_fmt(value)}", f"must be a number, got {_type_name(value)}")
        try:
            out = float(value)  # type: ignore[arg-type]
        except OverflowError:  # an integer of hundreds of digits
            self.fail(f"{key} = {_fmt(value)}", "is out of the range of a 64-bit float (about 1.8e308)")
        if not math.isfinite(out):
            self.fail(f"{key} = {_fmt(value)}", "must be finite")
        return out

    def integer(self, name: str, default: object = _MISSING, what: str = "") -> int:
        value = self.raw(name, default, what)
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float):  # 2.0 is a float in TOML: show it as written
                self.fail(f"{self.key(name)} = {value!r}", "must be an integer (no decimal point or exponent)")
            self.value_error(name, value, f"must be an integer, got {_type_name(value)}")
        if not -(2**63) <= value < 2**64:
            self.fail(f"{self.key(name)} = {_fmt(value)}", "is out of the range of a 64-bit integer")
        return value

    def boolean(self, name: str, default: object = _MISSING) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            self.value_error(name, value, f"must be true or false, got {_type_name(value)}")
        return value

    def string(self, name: str, default: object = _MISSING) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            self.value_error(name, value, f"must be a string, got {_type_name(value)}")
        return value

    def vector(self, name: str, n: int | None, default: object = _MISSING, what: str = "") -> tuple[float, ...]:
        """A list of ``n`` numbers (any length if ``n`` is None)."""
        value = self.raw(name, default, what)
        return self._as_vector(self.key(name), value, n)

    def _as_vector(self, key: str, value: object, n: int | None) -> tuple[float, ...]:
        size = f"{n} numbers" if n is not None else "numbers"
        if not isinstance(value, list):
            self.fail(f"{key} = {_fmt(value)}", f"must be an array of {size}, got {_type_name(value)}")
        if n is not None and len(value) != n:
            self.fail(f"{key} = {_fmt(value)}", f"must have {n} values, got {len(value)}")
        return tuple(self._as_number(f"{key}[{i}]", v) for i, v in enumerate(value))

    def build(
        self, name: str, value: object, make: Callable[[], Any], keys: dict[str, tuple[str, object]] | None = None
    ) -> Any:
        """Call a dataclass constructor. A ParameterError it raises for a field listed in
        ``keys`` (``{field: (dotted key, value as written)}``) is reported at that key with the
        error's reason; any other at ``name`` (or this table)."""
        try:
            return make()
        except ParameterError as exc:
            if keys is not None and exc.field in keys:
                key, raw = keys[exc.field]
                self.fail_at(key if raw is _MISSING else f"{key} = {_fmt(raw)}", exc)
            if not name and not self.path:
                raise ScenarioError(f"{self.source}: {exc}") from None
            self.fail(f"{self.key(name)} = {_fmt(value)}" if name else self.path, f"is invalid: {exc}")


def _read_overrides(top: _Table, name: str, cls: type, base: Any = None, other_keys: tuple[str, ...] = ()) -> Any:
    """``[params]`` / ``[gains]``: fields of QuadParams / Gains overridden by name (of ``base``,
    or of the defaults); ``other_keys`` are allowed in the table too and read elsewhere."""
    names = tuple(f.name for f in dataclasses.fields(cls))
    base = cls() if base is None else base
    table = top.table(name, (*other_keys, *names))
    if table is None:
        return base
    changes: dict[str, Any] = {}
    for key, value in table.data.items():
        if key in other_keys:
            continue
        if isinstance(value, list):
            value = tuple(value)
        # One field at a time, so that the dataclass's own error is pinned to its key.
        table.build(key, table.data[key], lambda key=key, value=value: dataclasses.replace(base, **{key: value}))
        changes[key] = value
    return table.build("", None, lambda: dataclasses.replace(base, **changes))


def _read_gains(top: _Table) -> Gains | GainRule:
    """``[gains]``: ``preset = "paper"`` (the paper's gains) or ``"rule"`` (the gain rule's for
    the vehicle and rate), changed by the other keys. Without the table: the rule. A table
    without ``preset`` keeps its old meaning: the paper's gains, changed by its keys."""
    if not top.has("gains"):
        return GainRule()
    paper = _read_overrides(top, "gains", Gains, other_keys=("preset",))
    table = top.table("gains", tuple(top.data["gains"]))  # read and checked above: a table
    assert table is not None
    preset = table.string("preset", "paper")
    if preset not in GAINS_PRESETS:
        table.value_error("preset", preset, f"is not a gains preset (use {' or '.join(map(repr, GAINS_PRESETS))})")
    if preset == "paper":
        return paper
    return GainRule({k: getattr(paper, k) for k in table.data if k != "preset"})


def _read_vehicle(top: _Table) -> dict[str, Any]:
    """``[vehicle]``: a preset and/or inline ``params`` and ``actuators``, the payload; or the
    paper's ``[params]`` alone. Returns the Scenario fields it sets."""
    table = top.table("vehicle", _VEHICLE_KEYS)
    if table is None:
        return {"params": _read_overrides(top, "params", QuadParams)}
    if top.has("params"):
        top.fail("params", "cannot stand beside [vehicle]: write the vehicle's parameters in [vehicle.params]")
    base = None
    if table.has("preset"):
        name = table.string("preset")
        base = table.build("preset", name, lambda: vehicle(name), {"vehicle": ("vehicle.preset", name)})
    label = table.string("name", base.name if base is not None else "custom")
    payload = table.number("payload", 0.0)
    params = _read_overrides(table, "params", QuadParams, base.params if base is not None else None)
    actuators = base.actuators if base is not None else None
    raw = table.raw("actuators", None)
    if raw is False:
        actuators = None
    elif raw is not None:
        sub = table.table("actuators", _ACTUATOR_KEYS)
        assert sub is not None
        values = {} if actuators is None else actuators.as_dict()
        for key in ("omega_min", "omega_max", "motor_tau"):
            if sub.has(key):
                values[key] = sub.number(key)
        if sub.has("layout"):
            values["layout"] = sub.string("layout")
        if "omega_max" not in values:
            sub.fail(sub.key("omega_max"), "is missing (required without a preset: the top rotor speed in rad/s)")
        actuators = sub.build("", None, lambda: Actuators(**values))
    return {"params": params, "actuators": actuators, "vehicle_name": label, "payload": payload}


def _read_air(top: _Table) -> dict[str, Any]:
    """``[air]``: ``drag`` (N s/m per earth axis) and ``[air.wind]``."""
    table = top.table("air", ("drag", "wind"))
    if table is None:
        return {}
    drag = table.vector("drag", 3, [0.0, 0.0, 0.0], what="[x, y, z] in N s/m")
    wind = None
    sub = table.table("wind", _WIND_KEYS)
    if sub is not None:
        mean = sub.vector("mean", 3, [0.0, 0.0, 0.0])
        gust_sd = sub.vector("gust_sd", 3, [0.0, 0.0, 0.0])
        gust_time = sub.number("gust_time", 1.0)
        seed = sub.integer("seed", 0)
        keys: dict[str, tuple[str, object]] = {
            "Wind.gust_sd": ("air.wind.gust_sd", list(gust_sd)),
            "Wind.gust_time": ("air.wind.gust_time", gust_time),
            "Wind.seed": ("air.wind.seed", seed),
        }
        wind = sub.build("", None, lambda: Wind(mean=mean, gust_sd=gust_sd, gust_time=gust_time, seed=seed), keys)
    return {"drag": drag, "wind": wind}


def _read_sensors(top: _Table) -> Sensors | None:
    """``[sensors]``: noise standard deviations per state group (like ``[initial_state]``),
    ``seed`` and ``delay``; a table with only ``[sensors.imu]`` or ``[sensors.position_sensor]``
    in it leaves what the controller sees exact (``None``). (The position sensor's table is
    not ``[sensors.position]``: that key is the position noise's.)"""
    table = top.table("sensors", (*_STATE_KEYS, "seed", "delay", "imu", "position_sensor", "estimator"))
    if table is None or not set(table.data) - {"imu", "position_sensor", "estimator"}:
        return None
    groups = [table.vector(key, 3, [0.0, 0.0, 0.0]) for key in _STATE_KEYS]
    sd = tuple(v for g in groups for v in g)
    seed = table.integer("seed", 0)
    delay = table.boolean("delay", False)
    noise_sd = sd if any(sd) else None
    keys: dict[str, tuple[str, object]] = {
        f"Sensors.noise_sd[{i}]": (f"sensors.{_STATE_KEYS[i // 3]}[{i % 3}]", v) for i, v in enumerate(sd)
    }
    keys["Sensors.seed"] = ("sensors.seed", seed)
    return table.build("", None, lambda: Sensors(noise_sd=noise_sd, seed=seed, delay=delay), keys)


def _read_imu(sensors: _Table) -> Imu | None:
    """``[sensors.imu]``: a ``preset`` (``"bmi088"``, the default) changed by the other keys,
    each one number for every axis or ``[x, y, z]``, and ``seed``."""
    sub = sensors.table("imu", ("preset", *_IMU_KEYS, "seed"))
    if sub is None:
        return None
    name = sub.string("preset", "bmi088")
    if name not in IMU_PRESETS:
        sub.value_error("preset", name, f"is not an IMU preset (use {' or '.join(map(repr, IMU_PRESETS))})")
    changes: dict[str, Any] = {}
    keys: dict[str, tuple[str, object]] = {}
    for key in _IMU_KEYS:
        if not sub.has(key):
            continue
        raw = sub.raw(key)
        changes[key] = sub.vector(key, 3) if isinstance(raw, list) else sub.number(key)
        for c in range(3):
            keys[f"Imu.{key}[{c}]"] = (sub.key(key), raw)
    changes["seed"] = sub.integer("seed", 0)
    keys["Imu.seed"] = (sub.key("seed"), changes["seed"])
    return sub.build("", None, lambda: Imu.preset(name, **changes), keys)


def _read_position_sensor(sensors: _Table) -> PositionSensor | None:
    """``[sensors.position_sensor]``: a ``preset`` (``"mocap"``, ``"gps"``; the ``kind``'s, or
    ``"mocap"``) changed by the other keys; ``attitude = false`` drops a mocap's attitude."""
    allowed = ("preset", "kind", *_POSITION_NUMBERS, "attitude", "dropouts", "outliers", "seed")
    sub = sensors.table("position_sensor", allowed)
    if sub is None:
        return None
    kind = sub.string("kind", None) if sub.has("kind") else None
    name = sub.string("preset", kind if kind in POSITION_PRESETS else "mocap")
    if name not in POSITION_PRESETS:
        sub.value_error(
            "preset", name, f"is not a position sensor preset (use {' or '.join(map(repr, POSITION_PRESETS))})"
        )
    changes: dict[str, Any] = {}
    keys: dict[str, tuple[str, object]] = {}
    if kind is not None:
        changes["kind"] = kind
        keys["PositionSensor.kind"] = (sub.key("kind"), kind)
    for key in _POSITION_NUMBERS:
        if sub.has(key):
            changes[key] = sub.number(key)
            keys[f"PositionSensor.{key}"] = (sub.key(key), changes[key])
    if sub.has("attitude") and not sub.boolean("attitude"):
        if sub.has("attitude_sd"):
            sub.fail(sub.key("attitude_sd"), "cannot stand beside attitude = false")
        changes["attitude_sd"] = None
    if sub.has("dropouts"):
        raw = sub.raw("dropouts")
        if not isinstance(raw, list):
            sub.value_error("dropouts", raw, f"must be an array of [start, end] in s, got {_type_name(raw)}")
        changes["dropouts"] = tuple(sub._as_vector(f"{sub.key('dropouts')}[{i}]", w, 2) for i, w in enumerate(raw))
        keys["PositionSensor.dropouts"] = (sub.key("dropouts"), raw)
        for i, w in enumerate(raw):
            keys[f"PositionSensor.dropouts[{i}]"] = (f"{sub.key('dropouts')}[{i}]", w)
    if sub.has("outliers"):
        raw = sub.raw("outliers")
        if not isinstance(raw, list):
            sub.value_error("outliers", raw, f"must be an array of {{ time, offset }} tables, got {_type_name(raw)}")
        outliers = []
        for i, o in enumerate(raw):
            entry = _Table(sub.source, o, f"{sub.key('outliers')}[{i}]", ("time", "offset"))
            outliers.append((entry.number("time", what="s"), entry.vector("offset", 3, what="[x, y, z] in m")))
            keys[f"PositionSensor.outliers[{i}]"] = (entry.path, _MISSING)
        changes["outliers"] = tuple(outliers)
        keys["PositionSensor.outliers"] = (sub.key("outliers"), raw)
    changes["seed"] = sub.integer("seed", 0)
    keys["PositionSensor.seed"] = (sub.key("seed"), changes["seed"])
    return sub.build("", None, lambda: PositionSensor.preset(name, **changes), keys)


def _read_sensor_suite(top: _Table) -> SensorSuite | None:
    """``[sensors.imu]`` and ``[sensors.position_sensor]``: the onboard sensors (docs/estimation.md)."""
    if not isinstance(top.data.get("sensors"), dict):
        return None
    sensors = top.table("sensors", tuple(top.data["sensors"]))
    assert sensors is not None
    if not any(sensors.has(k) for k in ("imu", "position_sensor", "estimator")):
        return None
    return SensorSuite(
        imu=_read_imu(sensors), position=_read_position_sensor(sensors), estimator=_read_estimator(sensors)
    )


def _read_estimator(sensors: _Table) -> OnboardEstimator | None:
    """``[sensors.estimator]``: the controller flies on the onboard estimator's estimate; every
    setting of :class:`OnboardEstimator` may be given, the rest are matched to the sensors."""
    sub = sensors.table("estimator", (*ESTIMATOR_FIELDS, "initial_error"))
    if sub is None:
        return None
    changes: dict[str, Any] = {}
    keys: dict[str, tuple[str, object]] = {}
    for key in ESTIMATOR_FIELDS:
        if sub.has(key):
            changes[key] = sub.number(key)
            keys[f"OnboardEstimator.{key}"] = (sub.key(key), changes[key])
    if sub.has("initial_error"):
        changes["initial_error"] = sub.vector("initial_error", 9)
        keys["OnboardEstimator.initial_error"] = (sub.key("initial_error"), list(changes["initial_error"]))
    return sub.build("", None, lambda: OnboardEstimator(**changes), keys)


def _suite_keys(suite: SensorSuite | None) -> dict[str, tuple[str, object]]:
    """Where the rules of a flight about the suite (its position sensor against the control
    rate) stand in the file."""
    if suite is None or suite.position is None:
        return {}
    p = suite.position
    return {
        "Scenario.sensors.position_sensor.rate_hz": ("sensors.position_sensor.rate_hz", p.rate_hz),
        "Scenario.sensors.position_sensor.latency": ("sensors.position_sensor.latency", p.latency),
    }


def _build_piecewise(table: _Table, owner: str, make: Callable[[], Any]) -> Any:
    """Build a :class:`MinimumSnap` or a :class:`SampledTrajectory`; its error about
    ``owner.name`` is reported at ``trajectory.name``."""
    try:
        return make()
    except ParameterError as exc:
        field = exc.field or ""
        if field.startswith(owner + ".") or field == "file":
            table.fail_at("trajectory." + field.removeprefix(owner + "."), exc)
        table.fail("trajectory", f"is invalid: {exc}")


def _read_minimum_snap(table: _Table) -> MinimumSnap:
    waypoints_raw = table.raw("waypoints", what="an array of [x, y, z] in m")
    if not isinstance(waypoints_raw, list):
        table.value_error("waypoints", waypoints_raw, f"must be an array of [x, y, z], got {_type_name(waypoints_raw)}")
    waypoints = tuple(table._as_vector(f"trajectory.waypoints[{i}]", p, 3) for i, p in enumerate(waypoints_raw))
    times = table.vector("times", None) if table.has("times") else None
    speed = table.number("speed") if table.has("speed") else None
    yaw: float | tuple[float, ...] | None = None
    if table.has("yaw"):
        yaw = table.vector("yaw", None) if isinstance(table.data["yaw"], list) else table.number("yaw")
    return _build_piecewise(table, "MinimumSnap", lambda: MinimumSnap(waypoints, times=times, speed=speed, yaw=yaw))


def _read_samples(table: _Table, directory: str | None) -> SampledTrajectory:
    smoothing = table.number("smoothing") if table.has("smoothing") else None
    pieces = table.integer("pieces") if table.has("pieces") else None
    inline = [k for k in ("t", "position", "yaw") if table.has(k)]
    if table.has("file"):
        if inline:
            table.fail(f"trajectory.{inline[0]}", "cannot stand beside trajectory.file: give the samples one way")
        name = table.string("file")
        path = name if directory is None else os.path.join(directory, name)
        try:
            with open(path, "rb") as fh:
                raw = fh.read(MAX_CSV_BYTES + 1)
        except OSError as exc:
            table.value_error("file", name, f"cannot be read: {exc.strerror or exc}")
        if len(raw) > MAX_CSV_BYTES:
            table.value_error("file", name, f"is too large for a samples file (at most {MAX_CSV_BYTES:,} bytes)")
        columns = _build_piecewise(table, "SampledTrajectory", lambda: read_samples_csv(raw, name))
        t, position, yaw = columns
        made = _build_piecewise(
            table,
            "SampledTrajectory",
            lambda: SampledTrajectory(t, position, yaw=yaw, smoothing=smoothing, pieces=pieces, source=name),
        )
        return made
    t = table.vector("t", None, what="the sample times in s, or a file")
    rows = table.raw("position", what="an array of [x, y, z] in m, one per time")
    if not isinstance(rows, list):
        table.value_error("position", rows, f"must be an array of [x, y, z], got {_type_name(rows)}")
    position = tuple(table._as_vector(f"trajectory.position[{i}]", p, 3) for i, p in enumerate(rows))
    yaw = table.vector("yaw", None) if table.has("yaw") else None
    return _build_piecewise(
        table,
        "SampledTrajectory",
        lambda: SampledTrajectory(t, position, yaw=yaw, smoothing=smoothing, pieces=pieces),
    )


def _read_trajectory(
    top: _Table, directory: str | None = None
) -> Harmonic | Waypoints | MinimumSnap | SampledTrajectory:
    raw = top.raw("trajectory", what="a [trajectory] table")
    probe = _Table(top.source, raw, "trajectory", tuple(raw) if isinstance(raw, dict) else ())
    kind = probe.string("kind")
    if kind == "harmonic":
        table = _Table(top.source, raw, "trajectory", ("kind", "omega", *_AXES))
        omega = table.number("omega", what="rad/s")
        axes = {}
        for axis in _AXES:
            sub = table.table(axis, _AXIS_KEYS)
            if sub is None:
                axes[axis] = Axis()
                continue
            values = {k: sub.number(k, 0.0) for k in _AXIS_KEYS}
            axes[axis] = sub.build("", None, lambda values=values: Axis(**values))
        return table.build("", None, lambda: Harmonic(omega=omega, **axes))
    if kind == "waypoints":
        table = _Table(top.source, raw, "trajectory", ("kind", "points", "durations"))
        points_raw = table.raw("points", what="an array of [x, y, z, psi]")
        if not isinstance(points_raw, list):
            table.value_error("points", points_raw, f"must be an array of [x, y, z, psi], got {_type_name(points_raw)}")
        points = tuple(table._as_vector(f"trajectory.points[{i}]", p, 4) for i, p in enumerate(points_raw))
        durations = table.vector("durations", None, what="one duration in s per segment")
        keys: dict[str, tuple[str, object]] = {
            f"Waypoints.durations[{i}]": (f"trajectory.durations[{i}]", d) for i, d in enumerate(durations)
        }
        keys["Waypoints.points"] = ("trajectory.points", points_raw)
        keys["Waypoints.durations"] = ("trajectory.durations", table.data["durations"])
        return table.build("", None, lambda: Waypoints(points=points, durations=durations), keys)
    if kind == "minimum-snap":
        return _read_minimum_snap(_Table(top.source, raw, "trajectory", _MINIMUM_SNAP_KEYS))
    if kind == "samples":
        return _read_samples(_Table(top.source, raw, "trajectory", _SAMPLES_KEYS), directory)
    probe.value_error("kind", kind, f"is not a known trajectory kind (use {' or '.join(map(repr, _TRAJECTORY_KINDS))})")


def _onset_keys(onset: Sequence[float]) -> dict[str, tuple[str, object]]:
    """Where each channel's onset stands in the file, for errors about it."""
    return {f"Disturbances.onset[{c}]": (f"disturbances.{c}.onset", onset[i]) for i, c in enumerate(CHANNELS)}


def _read_disturbances(top: _Table) -> Disturbances:
    table = top.table("disturbances", CHANNELS)
    if table is None:
        return Disturbances()
    magnitude = [0.0] * 6
    onset = [0.0] * 6
    for i, channel in enumerate(CHANNELS):
        sub = table.table(channel, ("magnitude", "onset"))
        if sub is None:
            continue
        magnitude[i] = sub.number("magnitude", what="N for x, y, z; N m for phi, theta, psi")
        onset[i] = sub.number("onset", 0.0)
    make = lambda: Disturbances(magnitude=tuple(magnitude), onset=tuple(onset))  # noqa: E731
    return table.build("", None, make, _onset_keys(onset))


def _read_noise(top: _Table) -> Noise | None:
    table = top.table("noise", ("sd", "seed"))
    if table is None:
        return None
    sd_raw = table.raw("sd", what="one number or 6 numbers for x, y, z, phi, theta, psi, in N / N m")
    if isinstance(sd_raw, list):
        sd = table.vector("sd", 6)
        keys: dict[str, tuple[str, object]] = {
            f"Noise.sd[{c}]": (f"noise.sd[{i}]", sd[i]) for i, c in enumerate(CHANNELS)
        }
    else:
        sd = (table.number("sd"),) * 6
        keys = {f"Noise.sd[{c}]": ("noise.sd", sd_raw) for c in CHANNELS}
    seed = table.integer("seed", 0)
    keys["Noise.seed"] = ("noise.seed", seed)
    return table.build("", None, lambda: Noise(sd=sd, seed=seed), keys)


def _read_controller_options(top: _Table) -> ControllerOptions | None:
    """``[controller]``: ``output``, ``outer_rate_hz`` and ``attitude_loop`` (docs/controllers.md,
    "Outputs and loop rates"); without the table the paper's loop."""
    table = top.table("controller", _CONTROLLER_KEYS)
    if table is None:
        return None
    output = table.string("output", "thrust-torques")
    outer = table.number("outer_rate_hz", what="Hz") if table.has("outer_rate_hz") else None
    loop = table.string("attitude_loop") if table.has("attitude_loop") else None
    keys = _controller_keys("ControllerOptions", table.data)
    return table.build("", None, lambda: ControllerOptions(output, outer, loop), keys)


def _controller_keys(owner: str, table: dict[str, Any]) -> dict[str, tuple[str, object]]:
    """Where ``owner.<option>`` (``ControllerOptions.output``, or the flight's rules about the
    options under ``Scenario.controller_options``) stands in the file: ``controller.<option>``."""
    return {f"{owner}.{k}": (f"controller.{k}", table.get(k, _MISSING)) for k in _CONTROLLER_KEYS}


def _read(data: dict[str, Any], source: str, default_name: str, directory: str | None = None) -> Scenario:
    top = _Table(source, data, "", _TOP_KEYS)
    name = top.string("name", default_name)
    description = top.string("description", "")
    duration = top.number("duration", what="flight duration in s")
    rate_hz = top.number("rate_hz", 1000.0)
    substeps = top.integer("substeps", 1)
    uncertainty = top.boolean("uncertainty", True)

    state = top.table("initial_state", _STATE_KEYS, required=True)
    assert state is not None
    position = state.vector("position", 3, what="[x, y, z] in m")
    attitude = state.vector("attitude", 3, what="[phi, theta, psi] in rad")
    velocity = state.vector("velocity", 3, [0.0, 0.0, 0.0])
    attitude_rate = state.vector("attitude_rate", 3, [0.0, 0.0, 0.0])

    trajectory = _read_trajectory(top, directory)
    disturbances = _read_disturbances(top)
    noise = _read_noise(top)
    plant = _read_vehicle(top)
    plant.update(_read_air(top))
    sensors = _read_sensors(top)
    sensor_suite = _read_sensor_suite(top)
    controller_options = _read_controller_options(top)
    gains = _read_gains(top)
    initial_state = position + attitude + velocity + attitude_rate
    keys = {
        "Scenario.duration": ("duration", duration),
        "Scenario.rate_hz": ("rate_hz", rate_hz),
        "Scenario.substeps": ("substeps", substeps),
        "Scenario.payload": ("vehicle.payload", plant.get("payload", 0.0)),
        "Scenario.drag": ("air.drag", list(plant.get("drag", ()))),
        "Scenario.wind": ("air.wind", _MISSING),
        **_suite_keys(sensor_suite),
        **_controller_keys("Scenario.controller_options", top.data.get("controller", {})),
    }
    for i, c in enumerate(CHANNELS):
        keys[f"Scenario.disturbances.onset[{c}]"] = (f"disturbances.{c}.onset", disturbances.onset[i])
    for i, label in enumerate(STATE_LABELS):
        group = i // 3
        keys[f"Scenario.initial_state.{label}"] = (
            f"initial_state.{_STATE_KEYS[group]}",
            list(initial_state[3 * group : 3 * group + 3]),
        )
    if plant.get("actuators") is not None:
        for key, value in plant["actuators"].as_dict().items():
            keys[f"Scenario.actuators.{key}"] = (f"vehicle.actuators.{key}", value)
    return top.build(
        "",
        None,
        lambda: Scenario(
            name=name,
            description=description,
            trajectory=trajectory,
            initial_state=initial_state,
            duration=duration,
            gains=gains,
            sensors=sensors,
            sensor_suite=sensor_suite,
            controller_options=controller_options,
            **plant,
            disturbances=disturbances,
            uncertainty=uncertainty,
            noise=noise,
            rate_hz=rate_hz,
            substeps=substeps,
        ),
        keys,
    )


MAX_FILE_BYTES = 1 << 20
"""Largest scenario file read (1 MiB; the shipped ones are about 3 kB, and the most waypoints a
trajectory takes fit in about 40 kB): a larger file is refused before it is parsed."""
MAX_DEPTH = 8
"""Deepest nesting of tables and arrays in a scenario file (the format needs 4)."""


def _depth(value: object) -> int:
    """How deep tables and arrays nest in ``value`` (a number or string: 0), without recursion,
    so that a hostile file cannot exhaust the stack here."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > MAX_DEPTH:
            break
        if isinstance(v, dict):
            stack += [(x, d + 1) for x in v.values()]
        elif isinstance(v, list):
            stack += [(x, d + 1) for x in v]
    return deepest


def parse_scenario(
    text: str, source: str = "<string>", default_name: str = "scenario", directory: str | os.PathLike[str] | None = None
) -> Scenario:
    """A :class:`Scenario` from TOML ``text``; ``source`` names it in error messages. Text over
    :data:`MAX_FILE_BYTES` or nested deeper than :data:`MAX_DEPTH` is refused. A samples file
    that the trajectory names (``file = "path.csv"``) is read relative to ``directory`` (default:
    the working directory)."""
    if not isinstance(text, str):
        raise ScenarioError(f"{source}: the scenario must be TOML text (str), got {type(text).__name__}")
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{source}: {len(text):,} characters is too large for a scenario file (at most {MAX_FILE_BYTES:,} bytes)"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: tables or arrays nest too deep (at most {MAX_DEPTH} levels)") from None
    if _depth(data) > MAX_DEPTH:
        raise ScenarioError(f"{source}: tables or arrays nest too deep (at most {MAX_DEPTH} levels)")
    return _read(data, source, default_name, None if directory is None else os.fspath(directory))


def _parse_bytes(raw: bytes, source: str, default_name: str, directory: str | None = None) -> Scenario:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{source}: not UTF-8 text (TOML files are UTF-8): {exc}") from None
    return parse_scenario(text, source, default_name, directory)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read a scenario from a TOML file (format: ``docs/scenarios.md``).

    The scenario's ``name`` defaults to the file name without ``.toml``. Any problem raises
    :class:`ScenarioError` naming the file and the dotted key.
    """
    source = os.fspath(path)
    try:
        with open(source, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read the scenario file: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"{source}: too large for a scenario file (at most {MAX_FILE_BYTES:,} bytes)")
    directory = os.path.dirname(os.path.abspath(source))  # a samples file is read beside the scenario
    return _parse_bytes(raw, source, os.path.basename(source).removesuffix(".toml"), directory)


def _close_match(word: str, candidates: Sequence[str]) -> list[str]:
    """The closest candidate for a misspelt name."""
    return difflib.get_close_matches(word, candidates, n=1)


def _builtin_files() -> dict[str, Any]:
    folder = resources.files("quadctl").joinpath(_PACKAGE_DATA_DIR)
    return {
        entry.name[: -len(".toml")]: entry
        for entry in sorted(folder.iterdir(), key=lambda e: e.name)
        if entry.name.endswith(".toml") and entry.is_file()
    }


def builtin_scenario(name: str) -> Scenario:
    """One of the scenarios shipped with quadctl, by name (e.g. ``"paper-4.1"``)."""
    files = _builtin_files()
    if not isinstance(name, str) or name not in files:
        hint = _close_match(str(name), list(files))
        did_you_mean = f"; did you mean {hint[0]!r}?" if hint else ""
        raise ScenarioError(f"no built-in scenario named {name!r} (available: {', '.join(files)}){did_you_mean}")
    return _parse_bytes(files[name].read_bytes(), files[name].name, name)


def builtin_scenarios() -> dict[str, str]:
    """The shipped scenarios: ``{name: one-line description}``, sorted by name."""
    out = {}
    for name in _builtin_files():
        description = builtin_scenario(name).description.strip()
        out[name] = description.splitlines()[0] if description else ""
    return out


def resolve_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """A shipped scenario by name, or a user's TOML file by path (what the command line takes)."""
    text = os.fspath(name_or_path)
    if text.endswith(".toml") or os.path.isfile(text):
        return load_scenario(text)
    return builtin_scenario(text)


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _toml_string(text: str) -> str:
    escapes = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}
    out = []
    for ch in text:
        if ch in escapes:
            out.append(escapes[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _overrides(obj: Any) -> dict[str, Any]:
    default = type(obj)()
    return {
        f.name: getattr(obj, f.name)
        for f in dataclasses.fields(obj)
        if getattr(obj, f.name) != getattr(default, f.name)
    }


def scenario_to_toml(scenario: Scenario) -> str:
    """The TOML text of ``scenario``; :func:`parse_scenario` of it gives an equal scenario.

    Only the ``params`` that differ from the defaults are written. The gains are written as a
    ``[gains]`` table with their ``preset`` (``"paper"`` for a :class:`~quadctl.Gains`,
    ``"rule"`` for a :class:`~quadctl.GainRule`) and the fields that differ from the paper's
    gains, or the rule's changes.
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError("scenario_to_toml needs a Scenario")
    s = scenario
    v = _toml_value
    lines = [
        f"name = {v(s.name)}",
        f"description = {v(s.description)}",
        f"duration = {v(s.duration)}",
        f"rate_hz = {v(s.rate_hz)}",
        f"substeps = {v(s.substeps)}",
        f"uncertainty = {v(s.uncertainty)}",
        "",
        "[initial_state]",
        f"position = {v(s.initial_state[0:3])}",
        f"attitude = {v(s.initial_state[3:6])}",
        f"velocity = {v(s.initial_state[6:9])}",
        f"attitude_rate = {v(s.initial_state[9:12])}",
        "",
        "[trajectory]",
    ]
    traj = s.trajectory
    if isinstance(traj, Harmonic):
        lines += ['kind = "harmonic"', f"omega = {v(traj.omega)}"]
        for axis in _AXES:
            values = dict(zip(_AXIS_KEYS, getattr(traj, axis).as_tuple(), strict=True))
            lines.append(f"{axis} = {{ " + ", ".join(f"{k} = {v(x)}" for k, x in values.items()) + " }")
    elif isinstance(traj, MinimumSnap):
        lines += ['kind = "minimum-snap"', "waypoints = ["]
        lines += [f"    {v(p)}," for p in traj.waypoints]
        lines.append("]")
        lines.append(f"times = {v(traj.times)}" if traj.times is not None else f"speed = {v(traj.speed)}")
        if traj.yaw is not None:
            lines.append(f"yaw = {v(traj.yaw)}")
    elif isinstance(traj, SampledTrajectory):
        # The samples themselves, so that the scenario (and a result saved with it) keeps them.
        lines += ['kind = "samples"', f"t = {v(traj.t)}", "position = ["]
        lines += [f"    {v(p)}," for p in traj.position]
        lines.append("]")
        if traj.yaw is not None:
            lines.append(f"yaw = {v(traj.yaw)}")
        if traj.smoothing is not None:
            lines.append(f"smoothing = {v(traj.smoothing)}")
        if traj.pieces is not None:
            lines.append(f"pieces = {v(traj.pieces)}")
    else:
        lines += ['kind = "waypoints"', "points = ["]
        lines += [f"    {v(p)}," for p in traj.points]
        lines += ["]", f"durations = {v(traj.durations)}"]
    dist = s.disturbances
    active = [i for i in range(6) if dist.magnitude[i] != 0.0 or dist.onset[i] != 0.0]
    if active:
        lines += ["", "[disturbances]"]
        lines += [
            f"{CHANNELS[i]} = {{ magnitude = {v(dist.magnitude[i])}, onset = {v(dist.onset[i])} }}" for i in active
        ]
    if s.noise is not None:
        lines += ["", "[noise]", f"sd = {v(s.noise.sd)}", f"seed = {v(s.noise.seed)}"]
    sections: list[tuple[str, Any]] = []
    if s.vehicle_name == "paper" and s.actuators is None and s.payload == 0.0:
        sections.append(("params", s.params))
    else:
        lines += ["", "[vehicle]", f"name = {v(s.vehicle_name)}", f"payload = {v(s.payload)}"]
        if s.actuators is None:
            lines.append("actuators = false")
        changed = _overrides(s.params)
        if changed:
            lines += ["", "[vehicle.params]"] + [f"{k} = {v(x)}" for k, x in changed.items()]
        if s.actuators is not None:
            lines += ["", "[vehicle.actuators]"] + [f"{k} = {v(x)}" for k, x in s.actuators.as_dict().items()]
    if any(s.drag):
        lines += ["", "[air]", f"drag = {v(s.drag)}"]
        if s.wind is not None:
            w = s.wind
            lines += ["", "[air.wind]", f"mean = {v(w.mean)}", f"gust_sd = {v(w.gust_sd)}"]
            lines += [f"gust_time = {v(w.gust_time)}", f"seed = {v(w.seed)}"]
    if s.sensors is not None:
        m = s.sensors
        lines += ["", "[sensors]"]
        if m.noise_sd is not None:
            lines += [f"{key} = {v(m.noise_sd[3 * i : 3 * i + 3])}" for i, key in enumerate(_STATE_KEYS)]
        lines += [f"seed = {v(m.seed)}", f"delay = {v(m.delay)}"]
    if s.sensor_suite is not None:
        lines += _suite_toml(s.sensor_suite)
    if s.controller_options is not None:
        o = s.controller_options
        lines += ["", "[controller]", f"output = {v(o.output)}"]
        if o.outer_rate_hz is not None:
            lines.append(f"outer_rate_hz = {v(o.outer_rate_hz)}")
        if o.attitude_loop is not None:
            lines.append(f"attitude_loop = {v(o.attitude_loop)}")
    for title, obj in sections:
        changed = _overrides(obj)
        if changed:
            lines += ["", f"[{title}]"] + [f"{k} = {v(x)}" for k, x in changed.items()]
    if isinstance(s.gains, GainRule):
        lines += ["", "[gains]", 'preset = "rule"'] + [f"{k} = {v(x)}" for k, x in s.gains.changes]
    else:
        lines += ["", "[gains]", 'preset = "paper"'] + [f"{k} = {v(x)}" for k, x in _overrides(s.gains).items()]
    return "\n".join(lines) + "\n"


def _suite_toml(suite: SensorSuite) -> list[str]:
    """``[sensors.imu]`` and ``[sensors.position_sensor]`` with every value written out."""
    v = _toml_value
    lines: list[str] = []
    if suite.imu is not None:
        i = suite.imu
        lines += ["", "[sensors.imu]"] + [f"{k} = {v(getattr(i, k))}" for k in _IMU_KEYS]
        lines.append(f"seed = {v(i.seed)}")
    if suite.position is not None:
        p = suite.position
        lines += ["", "[sensors.position_sensor]", f"preset = {v(p.kind)}", f"kind = {v(p.kind)}"]
        lines += [f"{k} = {v(getattr(p, k))}" for k in _POSITION_NUMBERS if getattr(p, k) is not None]
        if p.attitude_sd is None:
            lines.append("attitude = false")
        lines.append(f"dropouts = {v([list(w) for w in p.dropouts])}")
        outliers = ", ".join(f"{{ time = {v(t)}, offset = {v(o)} }}" for t, o in p.outliers)
        lines += [f"outliers = [{outliers}]", f"seed = {v(p.seed)}"]
    if suite.estimator is not None:
        e = suite.estimator
        lines += ["", "[sensors.estimator]"]
        lines += [f"{k} = {v(getattr(e, k))}" for k in ESTIMATOR_FIELDS if getattr(e, k) is not None]
        lines.append(f"initial_error = {v(list(e.initial_error))}")
    return lines
