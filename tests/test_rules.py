"""One place for each rule: the constants and checks Python uses are the core's (``quadctl._core``)."""

from __future__ import annotations

import pytest

import quadctl
from quadctl import _core, batch
from quadctl.errors import ParameterError
from quadctl.model import labels
from quadctl.model.config import flight_config
from quadctl.model.vehicles import LAYOUTS
from quadctl.reference import closed_loop as reference_loop
from quadctl.reference import controllers as reference_controllers

S = quadctl.scenario("paper-4.1")
CALM = S.replace(disturbances=quadctl.Disturbances())


def test_controller_names_are_the_cores():
    assert quadctl.CONTROLLERS == tuple(_core.controller_names())
    assert tuple(reference_controllers.CONTROLLERS) == quadctl.CONTROLLERS


def test_flag_bits_are_the_cores():
    assert {name: getattr(labels, f"FLAG_{name}") for name in _core.FLAGS} == _core.FLAGS
    assert {n for n in labels.__all__ if n.startswith("FLAG_")} == {f"FLAG_{n}" for n in _core.FLAGS}
    bits = list(_core.FLAGS.values())
    assert all(b > 0 and b & (b - 1) == 0 for b in bits) and len(set(bits)) == len(bits)


def test_bytes_per_sample_is_the_cores():
    assert batch.STATE_BYTES_PER_SAMPLE == _core.BYTES_PER_SAMPLE == 417
    # What a recorded flight holds, counted from the arrays a SimResult really carries.
    r = quadctl.simulate(CALM.replace(duration=0.01, vehicle="crazyflie", rate_hz=500.0))
    n = len(r.t)
    arrays = [r.t, r.state, r.reference, r.control, r.rotor_commands, r.rotor_speeds, *r.diagnostics.values()]
    held = sum(a.nbytes for a in arrays)
    assert held == n * _core.BYTES_PER_SAMPLE


def test_layouts_limits_and_network_inputs_are_the_cores():
    assert LAYOUTS == _core.LAYOUTS == ("+", "x")
    assert quadctl.Scenario.MAX_SAMPLES == _core.MAX_STEPS
    assert quadctl.Waypoints.MAX_SEGMENTS == _core.MAX_SEGMENTS
    with pytest.raises(ParameterError, match=r"network_inputs must be one of 'paper', 'errors'"):
        quadctl.Gains(network_inputs="raw")
    assert {quadctl.Gains(network_inputs=n).network_inputs for n in _core.NETWORK_INPUTS} == set(_core.NETWORK_INPUTS)


def test_the_reference_keeps_its_own_envelope_equal_to_the_cores():
    """The reference is an independent implementation and keeps its copy; the bounds agree."""
    assert tuple(bound for _, bound, _ in reference_loop.ENVELOPE) == _core.ENVELOPE


@pytest.mark.parametrize(
    ("index", "field"),
    [(0, "initial_state.x"), (3, "initial_state.phi"), (4, "initial_state.theta"), (11, "initial_state.psid")],
)
def test_scenario_envelope_is_the_cores_check(index, field):
    bound = _core.ENVELOPE[index]
    inside = list(S.initial_state)
    inside[index] = bound
    S.replace(initial_state=tuple(inside))  # on the bound: accepted
    outside = list(S.initial_state)
    outside[index] = -1.01 * bound
    with pytest.raises(ParameterError, match=rf"Scenario\.{field} must be within \+-{bound:g} ") as info:
        S.replace(initial_state=tuple(outside))
    assert info.value.field == f"Scenario.{field}"


def test_validate_flight_names_the_field_of_a_raw_config():
    config = flight_config(S)
    assert _core.validate_flight(config) is None
    bad = dict(config, substeps=0)
    with pytest.raises(ParameterError, match=r"substeps must be an integer in \[1, 1000\], got 0") as info:
        _core.validate_flight(bad)
    assert info.value.field == "substeps" and info.value.reason.startswith("must be an integer")
    # The same rule from the Python API, with the Scenario's name for the field.
    with pytest.raises(ParameterError, match=r"Scenario\.substeps must be an integer in \[1, 1000\], got 1001") as info:
        S.replace(substeps=1001)
    assert info.value.field == "Scenario.substeps"


def test_number_of_periods_is_checked_by_the_core():
    with pytest.raises(
        ParameterError, match=r"Scenario\.duration = 0\.0004 s at rate_hz = 1000 Hz is 0 control periods"
    ):
        CALM.replace(duration=0.0004)
    with pytest.raises(
        ParameterError,
        match=r"is 100001000 control periods \(round\(duration \* rate_hz\)\); a flight has 1 to 100000000",
    ):
        CALM.replace(duration=1.0e5 + 1.0, rate_hz=1000.0)
    with pytest.raises(ParameterError, match=r"rate_hz = 1000000000 Hz is 1000000000 control periods") as info:
        CALM.replace(duration=1.0, rate_hz=1e9)  # the count, not the duration, is what is out of range
    assert info.value.field == "Scenario.duration"
    with pytest.raises(ParameterError, match=r"Scenario\.substeps must be an integer in \[1, 1000\], got -1"):
        CALM.replace(substeps=-1)  # as written, not as an unsigned count
    assert CALM.replace(duration=0.0005).steps == 1  # round half away from zero, as the core


@pytest.mark.parametrize(
    ("make", "config", "check", "field"),
    [
        (lambda: quadctl.QuadParams(izz=-1.0), {**quadctl.QuadParams().as_dict(), "izz": -1.0}, "params", "izz"),
        (lambda: quadctl.Gains(tilt_max=1.5), None, "gains", "tilt_max"),
        (lambda: quadctl.Gains(accel_ff=1.5), None, "gains", "accel_ff"),
        (lambda: quadctl.Gains(w_max=-1.0), None, "gains", "w_max"),
        (lambda: quadctl.Actuators(omega_max=100.0, omega_min=100.0), None, "actuators", "omega_min"),
    ],
)
def test_dataclass_ranges_are_the_cores_with_the_dataclass_name(make, config, check, field):
    """QuadParams, Gains and Actuators check types in Python and ask the core for the ranges:
    the message is the core's, under the dataclass's name."""
    owner = {"params": "QuadParams", "gains": "Gains", "actuators": "Actuators"}[check]
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == f"{owner}.{field}"
    if config is not None:
        with pytest.raises(ParameterError) as core:
            getattr(_core, f"validate_{check}")(config)
        assert core.value.field == f"{check}.{field}"
        assert str(info.value) == f"{owner}.{field}{core.value.after_field}"
