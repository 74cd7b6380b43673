"""Every rule once, in the core: one table of invalid inputs, each given to the Python API, to
the core's own check (``quadctl._core.validate_*`` build the core's ``Flight``, ``Waypoints``,
``Wind``, ... from a configuration dict and run its ``validate``, the function Rust programs
call), to the scenario-file reader, and to the C ABI where the input can reach it (a control
rate, a vehicle preset name). Each way in must give the same rule: the same field (as the
caller wrote it) and the same allowed range, word for word.
"""

from __future__ import annotations

import ctypes
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import firmware_library_dir

import quadctl
from quadctl import _core
from quadctl.errors import ParameterError, ScenarioError
from quadctl.io import parse_scenario
from quadctl.model.config import flight_config, gains_config, params_config, trajectory_config

ROOT = Path(__file__).resolve().parents[1]
S = quadctl.scenario("paper-4.1")
CALM = S.replace(disturbances=quadctl.Disturbances())
CF = S.replace(vehicle="crazyflie", rate_hz=500.0, uncertainty=False)
NAN, INF = math.nan, math.inf

BASE_TOML = """name = "one-rule"
duration = 40.0
rate_hz = 1000.0
substeps = 1

[initial_state]
position = [0.45, 0.05, 0.45]
attitude = [0.1, 0.1, 0.1]

[trajectory]
kind = "harmonic"
omega = 0.15707963267948966
x = { a = 0.5 }
y = { b = 0.5 }

[disturbances]
x = { magnitude = 5.0, onset = 5.0 }
z = { magnitude = 5.0, onset = 25.0 }
"""
WAYPOINTS_TOML = """[trajectory]
kind = "waypoints"
points = [[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 1, 0]]
durations = [5.0, 5.0]
"""


def _toml(old: str, new: str, waypoints: bool = False) -> str:
    base = BASE_TOML
    if waypoints:
        start = base.index("[trajectory]")
        base = base[:start] + WAYPOINTS_TOML + base[base.index("[disturbances]") :]
    assert old in base, old
    return base.replace(old, new)


def _flight(**changes: Any) -> dict[str, Any]:
    """The flight dict of the paper's Example 4.1 with ``changes``; ``initial_state`` as
    ``{index: value}``."""
    config = flight_config(S)
    for key, value in changes.items():
        if key == "initial_state":
            for i, v in value.items():
                config["initial_state"][i] = v
        else:
            config[key] = value
    return config


def _waypoints(points: list, durations: list) -> dict[str, Any]:
    return {"kind": "waypoints", "points": points, "durations": durations}


def _harmonic(**changes: Any) -> dict[str, Any]:
    config = trajectory_config(S.trajectory)
    config.update(changes)
    return config


def _controller(name: str = "rbfnn-intsmc", output: str = "thrust-torques", **options: Any) -> Any:
    """The core's controller of the paper's vehicle and gains at 1 kHz, straight from dicts."""
    return _core.Controller(
        name, params_config(S.params), gains_config(quadctl.Gains()), 1000.0, None, output, **options
    )


def _imu(**changes: Any) -> dict[str, Any]:
    """The BMI088 preset's IMU dict with ``changes``."""
    return {**_core.sensor_presets()["imu"]["bmi088"], **changes}


def _position(preset: str = "mocap", **changes: Any) -> dict[str, Any]:
    """A position sensor preset's dict with ``changes``."""
    return {**_core.sensor_presets()["position"][preset], **changes}


def _gym() -> Any:
    return pytest.importorskip("quadctl.gym.envs", exc_type=ImportError)


def _episodes(action: str = "wrench", reward: dict | None = None, max_tilt: float = 0.5, observe: str = "state") -> Any:
    """The core's episodes of the default hover environment, straight from dicts."""
    cfg = _gym().make_config()
    s = cfg.scenario
    limits = {"max_tilt": max_tilt, "max_position_error": 2.0, "max_attitude": 1.2}
    return _core.Episodes(
        flight_config(s), gains_config(s.gains), 1, action, cfg.decimation, cfg.max_steps, limits, reward or {}, observe
    )


@dataclass(frozen=True)
class Case:
    """One invalid input and where it goes in."""

    id: str
    python: Callable[[], object]
    """The Python API with the input."""
    field: str
    """The field its error names, as the caller wrote it."""
    core: Callable[[], object]
    """The core's check of the same input."""
    core_field: str
    toml: str | None = None
    """A scenario file with the input, and the key its error names (``toml_key``)."""
    toml_key: str | None = None
    c_abi: tuple[str, str, float] | None = None
    """``(controller, vehicle, rate_hz)`` for ``quadctl_controller_init_vehicle``."""


CASES = [
    # Rules of a whole flight: the Scenario asks Flight::validate.
    Case(
        "duration",
        lambda: S.replace(duration=-1.0),
        "Scenario.duration",
        lambda: _core.validate_flight(_flight(duration=-1.0)),
        "duration",
        _toml("duration = 40.0", "duration = -1"),
        "duration = -1",
    ),
    Case(
        "control periods",
        lambda: S.replace(duration=2e5),
        "Scenario.duration",
        lambda: _core.validate_flight(_flight(duration=2e5)),
        "duration",
        _toml("duration = 40.0", "duration = 200000"),
        "duration = 200000",
    ),
    Case(
        "rate",
        lambda: S.replace(rate_hz=0.0),
        "Scenario.rate_hz",
        lambda: _core.validate_flight(_flight(rate_hz=0.0)),
        "rate_hz",
        _toml("rate_hz = 1000.0", "rate_hz = 0"),
        "rate_hz = 0",
        ("rbfnn-intsmc", "paper", 0.0),
    ),
    Case(
        "rate nan",
        lambda: S.replace(rate_hz=NAN),
        "Scenario.rate_hz",
        lambda: _core.validate_rate(NAN),
        "rate_hz",
        c_abi=("pd-intsmc", "crazyflie", NAN),
    ),
    Case(
        "rate negative",
        lambda: S.replace(vehicle="crazyflie", rate_hz=-500.0),
        "Scenario.rate_hz",
        lambda: _core.validate_rate(-500.0),
        "rate_hz",
        c_abi=("se3", "x500", -500.0),
    ),
    Case(
        "substeps",
        lambda: S.replace(substeps=1001),
        "Scenario.substeps",
        lambda: _core.validate_flight(_flight(substeps=1001)),
        "substeps",
        _toml("substeps = 1", "substeps = 1001"),
        "substeps = 1001",
    ),
    Case(
        "initial tilt",
        lambda: S.replace(initial_state=(0.0,) * 4 + (1.6,) + (0.0,) * 7),
        "Scenario.initial_state.theta",
        lambda: _core.validate_flight(_flight(initial_state={4: 1.6})),
        "initial_state.theta",
        _toml("attitude = [0.1, 0.1, 0.1]", "attitude = [0.1, 1.6, 0.1]"),
        "initial_state.attitude = [0.1, 1.6, 0.1]",
    ),
    Case(
        "initial state nan",
        lambda: S.replace(initial_state=(NAN,) + (0.0,) * 11),
        "Scenario.initial_state.x",
        lambda: _core.validate_flight(_flight(initial_state={0: NAN})),
        "initial_state.x",
    ),
    Case(
        "onset after the end",
        lambda: S.replace(duration=20.0),
        "Scenario.disturbances.onset[z]",
        lambda: _core.validate_flight(_flight(duration=20.0)),
        "disturbances.onset[z]",
        _toml("duration = 40.0", "duration = 20"),
        "disturbances.z.onset = 25",
    ),
    Case(
        "payload",
        lambda: CF.replace(payload=-0.01),
        "Scenario.payload",
        lambda: _core.validate_flight(dict(flight_config(CF), payload=-0.01)),
        "payload",
        _toml("[disturbances]", '[vehicle]\npreset = "crazyflie"\npayload = -0.01\n\n[disturbances]').replace(
            "rate_hz = 1000.0", "rate_hz = 500.0"
        ),
        "vehicle.payload = -0.01",
    ),
    Case(
        "drag",
        lambda: S.replace(drag=(0.1, -0.1, 0.0)),
        "Scenario.drag",
        lambda: _core.validate_flight(_flight(drag=[0.1, -0.1, 0.0])),
        "drag",
        _toml("[disturbances]", "[air]\ndrag = [0.1, -0.1, 0.0]\n\n[disturbances]"),
        "air.drag = [0.1, -0.1, 0]",
    ),
    Case(
        "wind needs drag",
        lambda: S.replace(wind=quadctl.Wind(mean=(2.0, 0.0, 0.0))),
        "Scenario.wind",
        lambda: _core.validate_flight(
            _flight(wind={"mean": [2.0, 0.0, 0.0], "gust_sd": [0.0] * 3, "gust_time": 1.0, "seed": 0})
        ),
        "wind",
        _toml("[disturbances]", "[air]\n[air.wind]\nmean = [2.0, 0.0, 0.0]\n\n[disturbances]"),
        "air.wind",
    ),
    Case(
        "motor lag against the sub-step",
        lambda: CF.replace(actuators=quadctl.Actuators(omega_max=2500.0, motor_tau=1e-4)),
        "Scenario.actuators.motor_tau",
        lambda: _core.validate_flight(
            dict(flight_config(CF), actuators={"omega_min": 0.0, "omega_max": 2500.0, "motor_tau": 1e-4, "layout": "x"})
        ),
        "actuators.motor_tau",
        _toml(
            "[disturbances]", '[vehicle]\npreset = "crazyflie"\n[vehicle.actuators]\nmotor_tau = 1e-4\n\n[disturbances]'
        ).replace("rate_hz = 1000.0", "rate_hz = 500.0"),
        "vehicle.actuators.motor_tau = 0.0001",
    ),
    # The parts: each dataclass asks the core's check of its part.
    Case(
        "onset",
        lambda: quadctl.Disturbances(magnitude=(5.0,) * 6, onset=(-1.0,) + (0.0,) * 5),
        "Disturbances.onset[x]",
        lambda: _core.validate_disturbances({"magnitude": [5.0] * 6, "onset": [-1.0] + [0.0] * 5}),
        "disturbances.onset[x]",
        _toml("onset = 5.0 }", "onset = -1 }"),
        "disturbances.x.onset = -1",
    ),
    Case(
        "onset in a flight",
        lambda: S.replace(disturbances=quadctl.Disturbances(onset=(0.0,) * 5 + (-2.0,))),
        "Disturbances.onset[psi]",
        lambda: _core.validate_flight(_flight(onset=[0.0] * 5 + [-2.0])),
        "disturbances.onset[psi]",
    ),
    Case(
        "magnitude",
        lambda: quadctl.Disturbances(magnitude=(0.0,) * 5 + (INF,)),
        "Disturbances.magnitude[psi]",
        lambda: _core.validate_disturbances({"magnitude": [0.0] * 5 + [INF], "onset": [0.0] * 6}),
        "disturbances.magnitude[psi]",
    ),
    Case(
        "noise sd",
        lambda: quadctl.Noise(sd=(1.0,) * 4 + (-1.0, 1.0)),
        "Noise.sd[theta]",
        lambda: _core.validate_noise({"sd": [1.0] * 4 + [-1.0, 1.0], "seed": 0}),
        "noise.sd[theta]",
        _toml("[disturbances]", "[noise]\nsd = [1, 1, 1, 1, -1, 1]\n\n[disturbances]"),
        "noise.sd[4] = -1",
    ),
    Case(
        "noise sd in a flight",
        lambda: quadctl.Noise(sd=(-0.5,) * 6),
        "Noise.sd[x]",
        lambda: _core.validate_flight(_flight(noise={"sd": [-0.5] * 6, "seed": 1})),
        "noise.sd[x]",
    ),
    Case(
        "wind mean",
        lambda: quadctl.Wind(mean=(NAN, 0.0, 0.0)),
        "Wind.mean",
        lambda: _core.validate_wind({"mean": [NAN, 0.0, 0.0], "gust_sd": [0.0] * 3, "gust_time": 1.0, "seed": 0}),
        "wind.mean",
    ),
    Case(
        "gusts",
        lambda: quadctl.Wind(gust_sd=(0.0, -0.3, 0.0)),
        "Wind.gust_sd",
        lambda: _core.validate_wind({"mean": [0.0] * 3, "gust_sd": [0.0, -0.3, 0.0], "gust_time": 1.0, "seed": 0}),
        "wind.gust_sd",
        _toml("[disturbances]", "[air]\ndrag = [0.1, 0.1, 0.1]\n[air.wind]\ngust_sd = [0, -0.3, 0]\n\n[disturbances]"),
        "air.wind.gust_sd = [0, -0.3, 0]",
    ),
    Case(
        "gust time",
        lambda: quadctl.Wind(gust_time=0.0),
        "Wind.gust_time",
        lambda: _core.validate_wind({"mean": [0.0] * 3, "gust_sd": [0.0] * 3, "gust_time": 0.0, "seed": 0}),
        "wind.gust_time",
        _toml("[disturbances]", "[air]\ndrag = [0.1, 0.1, 0.1]\n[air.wind]\ngust_time = 0.0\n\n[disturbances]"),
        "air.wind.gust_time = 0",
    ),
    Case(
        "sensor noise",
        lambda: quadctl.Sensors(noise_sd=(0.0,) * 10 + (-0.1, 0.0)),
        "Sensors.noise_sd[10]",
        lambda: _core.validate_sensors({"noise_sd": [0.0] * 10 + [-0.1, 0.0], "seed": 0, "delay": False}),
        "sensors.noise_sd[10]",
        _toml("[disturbances]", "[sensors]\nattitude_rate = [0.0, -0.1, 0.0]\n\n[disturbances]"),
        "sensors.attitude_rate[1] = -0.1",
    ),
    # The onboard sensors: each dataclass asks the core's check of its part, the scenario the
    # rules against its control rate.
    Case(
        "imu noise density",
        lambda: quadctl.Imu(gyro_noise_density=(0.0, -1.0, 0.0)),
        "Imu.gyro_noise_density[1]",
        lambda: _core.validate_imu(_imu(gyro_noise_density=[0.0, -1.0, 0.0])),
        "sensors.imu.gyro_noise_density[1]",
        _toml("[disturbances]", "[sensors.imu]\ngyro_noise_density = [0, -1, 0]\n\n[disturbances]"),
        "sensors.imu.gyro_noise_density = [0, -1, 0]",
    ),
    Case(
        "imu bias",
        lambda: quadctl.Imu(accel_bias=(0.0, 0.0, INF)),
        "Imu.accel_bias[2]",
        lambda: _core.validate_imu(_imu(accel_bias=[0.0, 0.0, INF])),
        "sensors.imu.accel_bias[2]",
    ),
    Case(
        "imu bias walk",
        lambda: quadctl.Imu(accel_bias_walk=-1e-3),
        "Imu.accel_bias_walk[0]",
        lambda: _core.validate_imu(_imu(accel_bias_walk=[-1e-3] * 3)),
        "sensors.imu.accel_bias_walk[0]",
        _toml("[disturbances]", "[sensors.imu]\naccel_bias_walk = -1e-3\n\n[disturbances]"),
        "sensors.imu.accel_bias_walk = -0.001",
    ),
    Case(
        "position sensor rate",
        lambda: quadctl.PositionSensor(rate_hz=0.0),
        "PositionSensor.rate_hz",
        lambda: _core.validate_position_sensor(_position(rate_hz=0.0)),
        "sensors.position_sensor.rate_hz",
        _toml("[disturbances]", "[sensors.position_sensor]\nrate_hz = 0\n\n[disturbances]"),
        "sensors.position_sensor.rate_hz = 0",
    ),
    Case(
        "position sensor above the control rate",
        lambda: S.replace(sensor_suite=quadctl.SensorSuite(position=quadctl.PositionSensor(rate_hz=2000.0))),
        "Scenario.sensors.position_sensor.rate_hz",
        lambda: _core.validate_flight(_flight(sensor_suite={"imu": None, "position": _position(rate_hz=2000.0)})),
        "sensors.position_sensor.rate_hz",
        _toml("[disturbances]", "[sensors.position_sensor]\nrate_hz = 2000\n\n[disturbances]"),
        "sensors.position_sensor.rate_hz = 2000",
    ),
    Case(
        "position sensor latency",
        lambda: S.replace(sensor_suite=quadctl.SensorSuite(position=quadctl.PositionSensor(latency=0.5))),
        "Scenario.sensors.position_sensor.latency",
        lambda: _core.validate_flight(_flight(sensor_suite={"imu": None, "position": _position(latency=0.5)})),
        "sensors.position_sensor.latency",
        _toml("[disturbances]", "[sensors.position_sensor]\nlatency = 0.5\n\n[disturbances]"),
        "sensors.position_sensor.latency = 0.5",
    ),
    Case(
        "position sensor negative latency",
        lambda: quadctl.PositionSensor(latency=-0.01),
        "PositionSensor.latency",
        lambda: _core.validate_position_sensor(_position(latency=-0.01)),
        "sensors.position_sensor.latency",
    ),
    Case(
        "position noise",
        lambda: quadctl.PositionSensor.preset("gps", vertical_sd=-3.0),
        "PositionSensor.vertical_sd",
        lambda: _core.validate_position_sensor(_position("gps", vertical_sd=-3.0)),
        "sensors.position_sensor.vertical_sd",
        _toml("[disturbances]", '[sensors.position_sensor]\npreset = "gps"\nvertical_sd = -3\n\n[disturbances]'),
        "sensors.position_sensor.vertical_sd = -3",
    ),
    Case(
        "gps attitude",
        lambda: quadctl.PositionSensor.preset("gps", attitude_sd=0.01),
        "PositionSensor.attitude_sd",
        lambda: _core.validate_position_sensor(_position("gps", attitude_sd=0.01)),
        "sensors.position_sensor.attitude_sd",
        _toml("[disturbances]", '[sensors.position_sensor]\nkind = "gps"\nattitude_sd = 0.01\n\n[disturbances]'),
        "sensors.position_sensor.attitude_sd = 0.01",
    ),
    Case(
        "mocap velocity",
        lambda: quadctl.PositionSensor(velocity_vertical_sd=0.1),
        "PositionSensor.velocity_vertical_sd",
        lambda: _core.validate_position_sensor(_position(velocity_vertical_sd=0.1)),
        "sensors.position_sensor.velocity_vertical_sd",
    ),
    Case(
        "outlier probability",
        lambda: quadctl.PositionSensor(outlier_probability=1.5),
        "PositionSensor.outlier_probability",
        lambda: _core.validate_position_sensor(_position(outlier_probability=1.5)),
        "sensors.position_sensor.outlier_probability",
        _toml("[disturbances]", "[sensors.position_sensor]\noutlier_probability = 1.5\n\n[disturbances]"),
        "sensors.position_sensor.outlier_probability = 1.5",
    ),
    Case(
        "dropout window",
        lambda: quadctl.PositionSensor(dropouts=((2.0, 1.0),)),
        "PositionSensor.dropouts[0]",
        lambda: _core.validate_position_sensor(_position(dropouts=[[2.0, 1.0]])),
        "sensors.position_sensor.dropouts[0]",
        _toml("[disturbances]", "[sensors.position_sensor]\ndropouts = [[2.0, 1.0]]\n\n[disturbances]"),
        "sensors.position_sensor.dropouts[0] = [2, 1]",
    ),
    Case(
        "too many dropouts",
        lambda: quadctl.PositionSensor(dropouts=((0.0, 1.0),) * 9),
        "PositionSensor.dropouts",
        lambda: _core.validate_position_sensor(_position(dropouts=[[0.0, 1.0]] * 9)),
        "sensors.position_sensor.dropouts",
    ),
    Case(
        "outlier offset",
        lambda: quadctl.PositionSensor(outliers=((1.0, (NAN, 0.0, 0.0)),)),
        "PositionSensor.outliers[0]",
        lambda: _core.validate_position_sensor(_position(outliers=[{"time": 1.0, "offset": [NAN, 0.0, 0.0]}])),
        "sensors.position_sensor.outliers[0]",
    ),
    Case(
        "outlier time",
        lambda: quadctl.PositionSensor(outliers=((-1.0, (1.0, 0.0, 0.0)),)),
        "PositionSensor.outliers[0]",
        lambda: _core.validate_position_sensor(_position(outliers=[{"time": -1.0, "offset": [1.0, 0.0, 0.0]}])),
        "sensors.position_sensor.outliers[0]",
        _toml(
            "[disturbances]",
            "[sensors.position_sensor]\noutliers = [{ time = -1.0, offset = [1, 0, 0] }]\n\n[disturbances]",
        ),
        "sensors.position_sensor.outliers[0]",
    ),
    Case(
        "harmonic coefficient",
        lambda: quadctl.Axis(offset=1.0, b=NAN),
        "Axis.b",
        lambda: _core.validate_axis([1.0, 0.0, 0.0, NAN]),
        "axis.b",
    ),
    Case(
        "harmonic rate",
        lambda: quadctl.Harmonic(omega=INF),
        "Harmonic.omega",
        lambda: _core.validate_trajectory(_harmonic(omega=INF)),
        "trajectory.omega",
    ),
    Case(
        "harmonic coefficient in a flight",
        lambda: S.replace(trajectory=quadctl.Harmonic(omega=1.0, z=quadctl.Axis(rate=-INF))),
        "Axis.rate",
        lambda: _core.validate_flight(_flight(trajectory=_harmonic(z=[0.0, -INF, 0.0, 0.0]))),
        "trajectory.z.rate",
    ),
    Case(
        "one waypoint",
        lambda: quadctl.Waypoints(points=((0.0, 0.0, 1.0, 0.0),), durations=()),
        "Waypoints.points",
        lambda: _core.validate_trajectory(_waypoints([[0.0, 0.0, 1.0, 0.0]], [])),
        "trajectory.points",
        _toml(
            "points = [[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 1, 0]]\ndurations = [5.0, 5.0]",
            "points = [[0, 0, 1, 0]]\ndurations = []",
            waypoints=True,
        ),
        "trajectory.points = [[0, 0, 1, 0]]",
    ),
    Case(
        "too many waypoints",
        lambda: quadctl.Waypoints(points=((0.0,) * 4,) * 34, durations=(1.0,) * 33),
        "Waypoints.points",
        lambda: _core.validate_trajectory(_waypoints([[0.0] * 4] * 34, [1.0] * 33)),
        "trajectory.points",
    ),
    Case(
        "one duration per segment",
        lambda: quadctl.Waypoints(points=((0.0,) * 4,) * 3, durations=(5.0,)),
        "Waypoints.durations",
        lambda: _core.validate_trajectory(_waypoints([[0.0] * 4] * 3, [5.0])),
        "trajectory.durations",
        _toml("durations = [5.0, 5.0]", "durations = [5.0]", waypoints=True),
        "trajectory.durations = [5]",
    ),
    Case(
        "segment duration",
        lambda: quadctl.Waypoints(points=((0.0,) * 4,) * 3, durations=(5.0, 0.0)),
        "Waypoints.durations[1]",
        lambda: _core.validate_trajectory(_waypoints([[0.0] * 4] * 3, [5.0, 0.0])),
        "trajectory.durations[1]",
        _toml("durations = [5.0, 5.0]", "durations = [5.0, 0.0]", waypoints=True),
        "trajectory.durations[1] = 0",
    ),
    Case(
        "waypoint coordinate",
        lambda: quadctl.Waypoints(points=((0.0,) * 4, (0.0, NAN, 0.0, 0.0)), durations=(5.0,)),
        "Waypoints.points[1]",
        lambda: _core.validate_trajectory(_waypoints([[0.0] * 4, [0.0, NAN, 0.0, 0.0]], [5.0])),
        "trajectory.points[1]",
    ),
    Case(
        "mass",
        lambda: quadctl.QuadParams(m=-0.74),
        "QuadParams.m",
        lambda: _core.validate_params({**params_config(quadctl.QuadParams()), "m": -0.74}),
        "params.m",
        _toml("[disturbances]", "[params]\nm = -0.74\n\n[disturbances]"),
        "params.m = -0.74",
    ),
    Case(
        "motor lag",
        lambda: quadctl.Actuators(omega_max=1000.0, motor_tau=-0.01),
        "Actuators.motor_tau",
        lambda: _core.validate_actuators({"omega_min": 0.0, "omega_max": 1000.0, "motor_tau": -0.01, "layout": "+"}),
        "actuators.motor_tau",
    ),
    Case(
        "idle speed",
        lambda: quadctl.Actuators(omega_max=1000.0, omega_min=1000.0),
        "Actuators.omega_min",
        lambda: _core.validate_actuators({"omega_min": 1000.0, "omega_max": 1000.0, "motor_tau": 0.0, "layout": "+"}),
        "actuators.omega_min",
    ),
    # Names: the core lists them and checks them.
    Case(
        "vehicle preset",
        lambda: quadctl.vehicle("blimp"),
        "vehicle",
        lambda: _core.vehicle_preset("blimp"),
        "vehicle",
        _toml("[disturbances]", '[vehicle]\npreset = "blimp"\n\n[disturbances]'),
        'vehicle.preset = "blimp"',
        ("rbfnn-intsmc", "blimp", 500.0),
    ),
    Case(
        "vehicle preset of a scenario",
        lambda: S.replace(vehicle="px4"),
        "vehicle",
        lambda: _core.vehicle_preset("px4"),
        "vehicle",
        c_abi=("pd-intsmc", "px4", 250.0),
    ),
    Case(
        "gym action",
        lambda: _gym().make_config(action="thrust"),
        "action",
        lambda: _episodes(action="thrust"),
        "action",
    ),
    # The controller's outputs and loop rates (docs/controllers.md, "Outputs and loop rates").
    Case(
        "output name",
        lambda: quadctl.Controller("rbfnn-intsmc", output="torques"),
        "output",
        lambda: _controller(output="torques"),
        "output",
    ),
    Case(
        "outer rate divides",
        lambda: quadctl.Controller("rbfnn-intsmc", outer_rate_hz=300.0),
        "outer_rate_hz",
        lambda: _controller(outer_rate_hz=300.0),
        "outer_rate_hz",
    ),
    Case(
        "outer rate at most the rate",
        lambda: quadctl.Controller("rbfnn-intsmc", outer_rate_hz=2000.0),
        "outer_rate_hz",
        lambda: _controller(outer_rate_hz=2000.0),
        "outer_rate_hz",
    ),
    Case(
        "outer rate positive",
        lambda: quadctl.Controller("rbfnn-intsmc", outer_rate_hz=-1.0),
        "outer_rate_hz",
        lambda: _controller(outer_rate_hz=-1.0),
        "outer_rate_hz",
    ),
    Case(
        "attitude loop name",
        lambda: quadctl.Controller("rbfnn-intsmc", output="thrust-rates", attitude_loop="px4"),
        "attitude_loop",
        lambda: _controller(output="thrust-rates", attitude_loop="px4"),
        "attitude_loop",
    ),
    Case(
        "gym reward name",
        lambda: _gym().make_config(reward={"speed": 1.0}),
        "reward",
        lambda: _episodes(reward={"speed": 1.0}),
        "reward",
    ),
    Case(
        "gym reward value",
        lambda: _gym().make_config(reward={"crash": -INF}),
        "reward['crash']",
        lambda: _episodes(reward={"crash": -INF}),
        "reward.crash",
    ),
    Case(
        "gym tilt limit",
        lambda: _gym().make_config(action="attitude", max_tilt=1.5),
        "max_tilt",
        lambda: _episodes(action="attitude", max_tilt=1.5),
        "max_tilt",
    ),
    Case(
        "gym observation name",
        lambda: _gym().make_config(observe="truth"),
        "observe",
        lambda: _episodes(observe="truth"),
        "observe",
    ),
]


def _error(make: Callable[[], object], kind: type[Exception] = ParameterError) -> Any:
    with pytest.raises(kind) as info:
        make()
    return info.value


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_python_and_the_core_give_the_same_rule(case: Case):
    py = _error(case.python)
    core = _error(case.core)
    assert core.field == case.core_field, str(core)
    assert py.field == case.field, str(py)
    # The same allowed range (and the value) in the same words: Python only renamed the field
    # (and may add a hint at a misspelt name).
    hint = py.after_field.removeprefix(core.after_field)
    assert py.after_field.startswith(core.after_field) and re.fullmatch(r"(; did you mean '[\w-]+'\?)?", hint), (
        str(py),
        str(core),
    )
    assert str(py).startswith(case.field)


@pytest.mark.parametrize("case", [c for c in CASES if c.toml], ids=[c.id for c in CASES if c.toml])
def test_a_scenario_file_gives_the_same_rule_at_its_key(case: Case):
    message = str(_error(lambda: parse_scenario(case.toml, "one-rule.toml"), ScenarioError))
    core = _error(case.core)
    assert message.startswith(f"one-rule.toml: {case.toml_key}"), message
    assert core.after_field in message, (message, core.after_field)


def test_the_table_covers_every_way_in():
    assert len(CASES) >= 35
    assert sum(c.toml is not None for c in CASES) >= 18
    assert sum(c.c_abi is not None for c in CASES) >= 5
    assert len({c.id for c in CASES}) == len(CASES)
    # The parts of a flight and the flight itself all have rows.
    fields = {c.core_field.split("[")[0].split(".")[0] for c in CASES}
    assert {"duration", "rate_hz", "disturbances", "noise", "wind", "sensors", "trajectory", "axis"} <= fields
    assert {"params", "actuators", "payload", "drag", "vehicle", "action", "reward", "max_tilt"} <= fields


# ---------------------------------------------------------------------------------------------
# The C ABI
# ---------------------------------------------------------------------------------------------

QUADCTL_ERR_UNKNOWN_VEHICLE = -4
QUADCTL_ERR_BAD_RATE = -5


@pytest.fixture(scope="module")
def c_abi():
    """The C library (the firmware build of rust/quadctl-ffi, as tests/test_ffi.py builds it),
    loaded with ctypes."""
    lib = ctypes.CDLL(str(firmware_library_dir() / "libquadctl_ffi.so"))
    lib.quadctl_controller_size.restype = ctypes.c_size_t
    lib.quadctl_controller_align.restype = ctypes.c_size_t
    lib.quadctl_controller_init_vehicle.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_double]
    lib.quadctl_controller_init_vehicle.restype = ctypes.c_int
    lib.quadctl_error_message.argtypes = [ctypes.c_int]
    lib.quadctl_error_message.restype = ctypes.c_char_p
    assert lib.quadctl_controller_align() <= ctypes.alignment(ctypes.c_uint64)
    storage = (ctypes.c_uint64 * (lib.quadctl_controller_size() // 8))()

    def init(controller: str, vehicle: str, rate_hz: float) -> tuple[int, str]:
        code = lib.quadctl_controller_init_vehicle(storage, controller.encode(), vehicle.encode(), rate_hz)
        return code, lib.quadctl_error_message(code).decode()

    assert init("rbfnn-intsmc", "crazyflie", 500.0) == (0, "ok")
    return init


@pytest.mark.parametrize("case", [c for c in CASES if c.c_abi], ids=[c.id for c in CASES if c.c_abi])
def test_the_c_abi_gives_the_same_rule(c_abi, case: Case):
    code, message = c_abi(*case.c_abi)
    core = _error(case.core)
    py = _error(case.python)
    if case.core_field == "rate_hz":
        # "rate_hz must be finite and > 0": the core's rule, less the value.
        assert code == QUADCTL_ERR_BAD_RATE
        assert f"{core.field} {core.reason}".startswith(message), (message, str(core))
        assert py.reason.startswith(message.removeprefix("rate_hz "))
    else:
        # "unknown vehicle name (paper, crazyflie, ...)": the core's list of presets.
        assert code == QUADCTL_ERR_UNKNOWN_VEHICLE
        names = ", ".join(_core.VEHICLES)
        assert message.endswith(f"({names})"), message
        assert core.reason.startswith(f"must be one of {names}, got "), str(core)
        assert py.reason.startswith(core.reason)


# ---------------------------------------------------------------------------------------------
# What Python keeps: the types
# ---------------------------------------------------------------------------------------------

REAL_NUMBERS = [
    2,
    2.0,
    np.float16(2.0),
    np.float32(2.0),
    np.float64(2.0),
    np.longdouble(2.0),
    np.int8(2),
    np.int64(2),
    np.uint16(2),
    Fraction(4, 2),
]


@pytest.mark.parametrize("value", REAL_NUMBERS, ids=[type(v).__name__ for v in REAL_NUMBERS])
def test_every_real_number_type_is_accepted_as_its_float(value):
    assert quadctl.QuadParams(m=value).m == 2.0
    assert quadctl.Actuators(omega_max=1000.0, motor_tau=value).motor_tau == 2.0
    s = CALM.replace(duration=value, rate_hz=value, payload=value)
    assert (s.duration, s.rate_hz, s.payload, s.steps) == (2.0, 2.0, 2.0, 4)
    assert all(type(v) is float for v in (s.duration, s.rate_hz, s.payload))
    assert quadctl.Disturbances(onset=(value,) * 6).onset == (2.0,) * 6
    assert quadctl.Waypoints(points=((0.0,) * 4, (value,) * 4), durations=(value,)).durations == (2.0,)


@pytest.mark.parametrize(
    ("value", "kind"),
    [("2", "str"), (True, "bool"), (2 + 0j, "complex"), (np.complex64(2), "complex64"), (None, "NoneType")],
)
def test_other_types_are_refused_by_python_naming_the_field(value, kind):
    for make, field in [
        (lambda: quadctl.QuadParams(izz=value), "QuadParams.izz"),
        (lambda: quadctl.Actuators(omega_max=value), "Actuators.omega_max"),
        (lambda: S.replace(payload=value), "Scenario.payload"),
        (lambda: quadctl.Wind(gust_time=value), "Wind.gust_time"),
        (lambda: quadctl.Noise(sd=(1.0,) * 5 + (value,)), "Noise.sd"),
        (lambda: quadctl.Axis(a=value), "Axis.a"),
    ]:
        error = _error(make)
        assert error.field == field
        assert str(error) == f"{field} must be a real number, got {kind}"


def test_an_integer_too_large_for_a_float_meets_the_cores_range():
    error = _error(lambda: quadctl.QuadParams(m=10**400))
    core = _error(lambda: _core.validate_params({**params_config(quadctl.QuadParams()), "m": INF}))
    assert (error.field, error.reason) == ("QuadParams.m", core.reason)


def test_what_python_accepts_is_what_the_core_accepts_at_the_edges():
    """On each bound the core draws: accepted on it, refused just past it, from Python."""
    steps = quadctl.Disturbances(magnitude=(5.0, 0.0, 5.0, 0.0, 0.0, 0.0), onset=(5.0, 40.0, 25.0, 0.0, 0.0, 0.0))
    S.replace(disturbances=steps, duration=25.0)  # the z step starts on the last sample: it acts
    assert _error(lambda: S.replace(disturbances=steps, duration=24.999)).field == "Scenario.disturbances.onset[z]"
    quadctl.Noise(sd=(0.0,) * 6)
    assert _error(lambda: quadctl.Noise(sd=(-1e-300,) + (0.0,) * 5)).field == "Noise.sd[x]"
    quadctl.Waypoints(points=((0.0,) * 4,) * 33, durations=(1.0,) * 32)
    h = 1.0 / (500.0 * 2)  # the RK4 sub-step at 500 Hz with 2 substeps
    CF.replace(substeps=2, actuators=quadctl.Actuators(omega_max=2500.0, motor_tau=h / 2, layout="x"))
    tight = quadctl.Actuators(omega_max=2500.0, motor_tau=h / 2 * (1 - 1e-12), layout="x")
    assert _error(lambda: CF.replace(substeps=2, actuators=tight)).field == "Scenario.actuators.motor_tau"


@pytest.mark.parametrize(
    ("check", "config", "field", "n"),
    [
        (_core.validate_flight, {**_flight(), "initial_state": [0.0] * 11}, "flight.initial_state", 12),
        (_core.validate_noise, {"sd": [1.0] * 5, "seed": 0}, "noise.sd", 6),
        (_core.validate_axis, [0.0] * 5, "axis", 4),
    ],
)
def test_the_cores_fixed_sizes_are_refused_naming_the_field(check, config, field, n):
    """The core's arrays have fixed sizes (12 states, 6 channels): the binding refuses another
    count naming the field, like every rule of the core. (The centers' count is the network's
    size: test_the_count_of_centers_is_the_cores_one_check.)"""
    error = _error(lambda: check(config))
    assert error.field == field
    assert error.reason.startswith(f"must have {n} values, got ")


@pytest.mark.parametrize("count", [2, 8, 64])
def test_the_count_of_centers_is_the_cores_one_check(count):
    """The count of the RBF centers is the network's size (7, 15, 31 or 63): Python passes any
    count on, and the core's one check (`Centers::from_slice`) names the field and the sizes, for
    the dataclass, a gains dict and a gain rule alike."""
    centers = [0.1] * count
    for make, field in [
        (lambda: quadctl.Gains(centers=centers), "Gains.centers"),
        (lambda: _core.validate_gains({**gains_config(quadctl.Gains()), "centers": centers}), "gains.centers"),
        (lambda: quadctl.GainRule({"centers": centers}), "Gains.centers"),
    ]:
        error = _error(make)
        assert error.field == field
        assert "must have 7, 15, 31 or 63 values (the network's sizes J)" in str(error)
