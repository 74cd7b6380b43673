"""Vehicles and actuators: the presets, their sources, and the errors a bad vehicle gets."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

import quadctl
from quadctl import Actuators, QuadParams, Vehicle

DOC = Path(__file__).resolve().parents[1] / "docs" / "vehicles.md"


def test_presets_come_from_the_core_and_include_the_named_vehicles():
    names = quadctl.vehicles()
    assert {"paper", "crazyflie", "hummingbird", "px4-sih", "x500"} <= set(names)
    paper = quadctl.vehicle("paper")
    assert paper.params == QuadParams() and paper.actuators is None
    for name in names:
        v = quadctl.vehicle(name)
        assert v.name == name
        if v.actuators is not None:
            assert v.actuators.omega_max == v.params.omega_max


@pytest.mark.parametrize(
    ("name", "thrust_to_weight", "hover_share"),
    [("crazyflie", 1.95, 0.716), ("hummingbird", 10.22, 0.313), ("px4-sih", 2.04, 0.70), ("x500", 1.69, 0.769)],
)
def test_thrust_to_weight_and_hover_speed_as_in_real_vehicles_md(name, thrust_to_weight, hover_share):
    v = quadctl.vehicle(name)
    assert v.thrust_to_weight == pytest.approx(thrust_to_weight, abs=0.02)
    assert v.hover_speed / v.actuators.omega_max == pytest.approx(hover_share, abs=0.005)
    assert v.hover_speed == pytest.approx(math.sqrt(v.params.m * v.params.g / (4 * v.params.b)))


def test_every_preset_is_documented_with_its_numbers():
    text = DOC.read_text()
    for name in quadctl.vehicles():
        v = quadctl.vehicle(name)
        rows = [line for line in text.splitlines() if line.startswith(f"| `{name}` |")]
        assert len(rows) == 1, f"docs/vehicles.md has no table row for {name}"
        numbers = {float(x) for x in re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e-?\d+)?", rows[0])}
        p = v.params
        for value in (p.m, p.ixx, p.izz, p.d, p.b, p.kappa):
            assert any(math.isclose(value, x, rel_tol=1e-9) for x in numbers), (name, value)
        if v.actuators is not None:
            assert v.actuators.omega_max in numbers and v.actuators.motor_tau in numbers


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"omega_max": -1.0}, r"Actuators\.omega_max must be finite and > 0"),
        ({"omega_max": math.nan}, r"Actuators\.omega_max must be finite"),
        ({"omega_max": 100.0, "omega_min": 100.0}, r"Actuators\.omega_min must be in \[0, omega_max\) rad/s, got 100"),
        ({"omega_max": 100.0, "omega_min": -5.0}, r"Actuators\.omega_min must be in \[0"),
        ({"omega_max": 100.0, "motor_tau": -0.01}, r"Actuators\.motor_tau must be finite and >= 0"),
        ({"omega_max": 100.0, "motor_tau": math.inf}, r"Actuators\.motor_tau must be finite"),
        ({"omega_max": 100.0, "layout": "h"}, r"Actuators\.layout must be one of '\+', 'x', got 'h'"),
        ({"omega_max": "fast"}, r"Actuators\.omega_max must be a real number"),
    ],
)
def test_bad_actuators_name_the_field_and_the_range(kwargs, match):
    with pytest.raises(quadctl.ParameterError, match=match):
        Actuators(**kwargs)


def test_unknown_vehicle_names_the_choices():
    with pytest.raises(quadctl.ParameterError, match=r"vehicle must be one of paper, crazyflie.*'crazyfly'.*crazyflie"):
        quadctl.vehicle("crazyfly")
    with pytest.raises(quadctl.ParameterError, match=r"Vehicle\.params must be a QuadParams"):
        Vehicle("mine", params={"m": 1.0})  # type: ignore[arg-type]


def test_controller_takes_the_vehicle():
    c = quadctl.Controller("pd-intsmc", vehicle="crazyflie")
    assert c.params == quadctl.vehicle("crazyflie").params
    assert c.rate_hz == 500.0
    assert quadctl.Controller("pd-intsmc").rate_hz == 1000.0
    own = Vehicle("mine", QuadParams(m=1.2), Actuators(omega_max=1400.0))
    c = quadctl.Controller("pd-intsmc", vehicle=own, params=QuadParams(m=1.3), rate_hz=250)
    assert (c.params.m, c.rate_hz, c.vehicle.name) == (1.3, 250.0, "mine")
    with pytest.raises(quadctl.ParameterError, match="vehicle must be one of"):
        quadctl.Controller("pd-intsmc", vehicle="blimp")
    weak = Vehicle("weak", QuadParams(m=1.2), Actuators(omega_max=900.0))
    with pytest.raises(quadctl.ParameterError, match=r"actuators.omega_max must be high enough for the rotors to lift"):
        quadctl.Controller("pd-intsmc", vehicle=weak)


def test_scenario_replace_vehicle_sets_params_and_actuators():
    s = quadctl.scenario("paper-4.3").replace(vehicle="hummingbird", rate_hz=500.0)
    v = quadctl.vehicle("hummingbird")
    assert (s.params, s.actuators, s.vehicle_name) == (v.params, v.actuators, "hummingbird")
    assert s.vehicle == v
    back = s.replace(vehicle=quadctl.vehicle("paper"))
    assert back.actuators is None and back.params == QuadParams()


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"payload": -0.1}, r"Scenario\.payload must be finite and >= 0 kg"),
        ({"drag": (0.1, -0.1, 0.0)}, r"Scenario\.drag must be finite and >= 0 N s/m"),
        ({"wind": quadctl.Wind(mean=(1.0, 0.0, 0.0))}, r"Scenario\.wind acts through drag"),
        (
            {"actuators": Actuators(omega_max=1000.0, motor_tau=1e-4)},
            r"Scenario\.actuators\.motor_tau must be 0 or at least half the RK4 sub-step",
        ),
        ({"sensors": "noisy"}, r"Scenario\.sensors must be a Sensors or None"),
    ],
)
def test_bad_plant_options_name_the_field(changes, match):
    with pytest.raises(quadctl.ParameterError, match=match):
        quadctl.scenario("paper-4.3").replace(**changes)


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [
        (quadctl.Wind, {"gust_sd": (1.0, -1.0, 0.0)}, r"Wind\.gust_sd must be finite and >= 0 m/s"),
        (quadctl.Wind, {"gust_time": 0.0}, r"Wind\.gust_time must be finite and > 0"),
        (quadctl.Wind, {"seed": -1}, r"Wind\.seed must be in \[0, 2\^64\)"),
        (quadctl.Sensors, {"noise_sd": (0.1,) * 11}, r"Sensors\.noise_sd must have 12 values"),
        (quadctl.Sensors, {"noise_sd": (-0.1,) * 12}, r"Sensors\.noise_sd\[0\] must be finite and >= 0"),
        (quadctl.Sensors, {"delay": 1}, r"Sensors\.delay must be true or false"),
    ],
)
def test_bad_wind_and_sensors(cls, kwargs, match):
    with pytest.raises(quadctl.ParameterError, match=match):
        cls(**kwargs)
