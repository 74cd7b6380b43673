"""Bad input gets a clear exception naming the field and its allowed range; nothing panics into Python."""

from __future__ import annotations

import numpy as np
import pytest

import quadctl
from quadctl import ParameterError
from quadctl.model.scenario_files import parse_scenario, scenario_to_toml

S = quadctl.scenario("paper-4.1")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: quadctl.QuadParams(m=-0.74), r"QuadParams\.m must be finite and > 0"),
        (lambda: quadctl.QuadParams(ixx=0.0), r"QuadParams\.ixx must be finite and > 0"),
        (lambda: quadctl.QuadParams(g=float("nan")), r"QuadParams\.g must be finite"),
        (lambda: quadctl.QuadParams(izz=float("inf")), r"QuadParams\.izz must be finite"),
        (lambda: quadctl.QuadParams(m="heavy"), r"QuadParams\.m must be a real number"),
        (lambda: quadctl.Gains(kv=0.0), r"Gains\.kv must be finite and > 0"),
        (lambda: quadctl.Gains(centers=(0.0, 1.0)), r"Gains\.centers must have 7, 15, 31 or 63 values"),
        (lambda: S.replace(rate_hz=0.0), r"Scenario\.rate_hz must be finite and > 0"),
        (lambda: S.replace(rate_hz=-100.0), r"Scenario\.rate_hz must be finite and > 0"),
        (lambda: S.replace(duration=float("nan")), r"Scenario\.duration must be finite"),
        (lambda: S.replace(substeps=0), r"Scenario\.substeps must be an integer in \[1, 1000\]"),
        (lambda: S.replace(initial_state=(0.0,) * 11), r"Scenario\.initial_state must have 12 values"),
        (lambda: S.replace(initial_state=(0, 0, 0, 0, 1.6, 0) + (0,) * 6), r"initial_state"),
        (lambda: quadctl.Noise(sd=(-1.0,) * 6), r"Noise\.sd\[x\] must be finite and >= 0"),
        (lambda: quadctl.Noise(seed=-1), r"Noise\.seed must be in \[0, 2\^64\)"),
        (lambda: quadctl.simulate(S, controller="pid"), r"controller must be one of rbfnn-intsmc"),
        (lambda: quadctl.simulate(S, backend="gpu"), r"backend must be one of rust, reference"),
        (lambda: quadctl.simulate(S, record=0), r"record must be 'full', 'metrics' or an integer >= 1"),
        (lambda: quadctl.simulate("paper-4.1"), r"scenario must be a quadctl.Scenario"),
        (lambda: quadctl.scenario("paper-9.9"), r"paper-9.9"),
        (lambda: quadctl.Controller("lqr"), r"controller must be one of"),
        (lambda: quadctl.vehicle("hummingbird").gains(output=5), r"^output must be a string, got int"),
        (lambda: quadctl.vehicle("hummingbird").gains(output="bogus"), r"^output must be one of thrust-torques"),
        (lambda: quadctl.vehicle("hummingbird").gains(attitude_loop="px4"), r"^attitude_loop must be one of se3"),
        (lambda: quadctl.Controller("rbfnn-intsmc", rate_hz=0), r"rate_hz must be finite and > 0"),
        (lambda: quadctl.Controller("rbfnn-intsmc", rate_hz=float("inf")), r"rate_hz must be finite and > 0"),
        (lambda: quadctl.Controller("rbfnn-intsmc", rate_hz="fast"), r"rate_hz must be a real number"),
        (lambda: quadctl.Controller().update(0.0, np.zeros(11), np.zeros(12)), r"state must have 12 values, got 11"),
        (lambda: quadctl.Controller().update(0.0, np.zeros(12), np.zeros(3)), r"setpoint must have 12 values, got 3"),
        (lambda: quadctl.Controller().update(0.0, np.full(12, np.nan), np.zeros(12)), r"state\[0\] \(x\) is nan"),
        (lambda: quadctl.Controller().update(np.inf, np.zeros(12), np.zeros(12)), r"t is inf"),
        (
            lambda: quadctl.setpoint("paper-4.1", 0.0),
            r"setpoint needs a Harmonic, a Waypoints, a MinimumSnap, a SampledTrajectory, a Scenario",
        ),
        (lambda: quadctl.Controller().update(0.0, "state", np.zeros(12)), r"state must be a sequence of 12"),
        (lambda: quadctl.dynamics.mass_matrix([0.1, 0.2]), r"eta must have 3 values, got 2"),
        (lambda: quadctl.dynamics.state_derivative(0, np.zeros(12), 1.0, [0, 0]), r"tau must have 3 values"),
        (lambda: quadctl.dynamics.mass_matrix(np.zeros((3, 3))), r"eta must have 3 values, got 9"),
    ],
)
def test_bad_input_raises_a_named_parameter_error(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


SE3_GAINS = ("se3_kp_xy", "se3_kp_z", "se3_kd_xy", "se3_kd_z", "se3_kr", "se3_kw")


@pytest.mark.parametrize("field", SE3_GAINS)
@pytest.mark.parametrize(
    ("value", "match"),
    [
        (0.0, "must be finite and > 0"),
        (-544.0, "must be finite and > 0"),
        (float("nan"), "must be finite"),
        (float("inf"), "must be finite"),
        ("stiff", "must be a real number"),
    ],
)
def test_bad_se3_gains_are_named(field, value, match):
    with pytest.raises(ParameterError, match=rf"Gains\.{field} {match}"):
        quadctl.Gains(**{field: value})
    with pytest.raises(ParameterError, match=rf"Gains\.{field} {match}"):
        S.replace(gains={field: value})


@pytest.mark.parametrize("field", SE3_GAINS)
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("-inf")])
def test_the_core_checks_se3_gains_on_its_own(field, value):
    """Gains dictionaries that bypass the dataclass, to a flight and to a controller."""
    from quadctl.model.config import flight_config, gains_config, params_config

    gains = gains_config(S.gains)
    gains[field] = value
    message = rf"gains\.{field} must be finite and > 0"
    with pytest.raises(ParameterError, match=message):
        quadctl._core.simulate(flight_config(S), gains, "se3")
    with pytest.raises(ParameterError, match=message):
        quadctl._core.Controller("se3", params_config(S.params), gains, 500.0)
    # Every controller validates every gain, used or not.
    with pytest.raises(ParameterError, match=message):
        quadctl._core.simulate(flight_config(S), gains, "rbfnn-intsmc")


def test_parameter_error_is_a_value_error():
    assert issubclass(ParameterError, ValueError)
    with pytest.raises(ValueError):
        quadctl.QuadParams(m=0)


def _with_lines(text: str, lines: str) -> str:
    """``text`` with its top-level keys in ``lines`` replaced, its tables in ``lines`` added."""
    top, _, tables = lines.partition("\n[")
    for line in top.splitlines():
        key = line.split("=")[0].strip()
        text = "\n".join(line if x.split("=")[0].strip() == key else x for x in text.splitlines())
    return text + ("\n[" + tables if tables else "")


@pytest.mark.parametrize(
    ("make", "core_field", "field", "toml", "key"),
    [
        # A reason that is a sentence of its own follows its field after a colon ...
        (
            lambda: quadctl.ControllerOptions(output="thrust-torques", attitude_loop="se3"),
            "attitude_loop",
            "ControllerOptions.attitude_loop",
            '\n[controller]\noutput = "thrust-torques"\nattitude_loop = "se3"\n',
            'controller.attitude_loop = "se3"',
        ),
        # ... one that goes on the field's sentence after a space, in every layer alike.
        (
            lambda: S.replace(rate_hz=-1.0),
            "rate_hz",
            "Scenario.rate_hz",
            "rate_hz = -1.0\n",
            "rate_hz = -1",
        ),
    ],
)
def test_every_layer_words_a_reason_as_the_core_does(make, core_field, field, toml, key):
    """Python and the scenario files rename the core's field and keep the rest of its message
    word for word, its separator included."""
    with pytest.raises(ParameterError) as py:
        make()
    assert py.value.field == field
    rest = str(py.value).removeprefix(field)
    assert rest.startswith((": ", " must ")), str(py.value)
    with pytest.raises(quadctl.ScenarioError) as file:
        parse_scenario(_with_lines(scenario_to_toml(S), toml), "s.toml")
    assert str(file.value) == f"s.toml: {key}{rest}"
    assert py.value.renamed(core_field).field == core_field
    assert str(py.value.renamed(core_field)) == core_field + rest


def test_the_core_validates_on_its_own():
    """Dictionaries that bypass the Python dataclasses are still checked by the core."""
    from quadctl.model.config import flight_config, gains_config

    flight = flight_config(S)
    flight["params"]["m"] = -1.0
    with pytest.raises(ParameterError, match=r"params\.m must be finite and > 0, got -1"):
        quadctl._core.simulate(flight, gains_config(S.gains), "rbfnn-intsmc")
    flight = flight_config(S)
    del flight["rate_hz"]
    with pytest.raises(ParameterError, match=r"flight\.rate_hz is missing"):
        quadctl._core.simulate(flight, gains_config(S.gains), "rbfnn-intsmc")
    flight = flight_config(S)
    flight["duration"] = "long"
    with pytest.raises(ParameterError, match=r"flight\.duration has the wrong type \(str\)"):
        quadctl._core.simulate(flight, gains_config(S.gains), "rbfnn-intsmc")
    gains = gains_config(S.gains)
    gains["k_n"] = 0.0
    with pytest.raises(ParameterError, match=r"gains\.k_n must be finite and > 0"):
        quadctl._core.simulate(flight_config(S), gains, "rbfnn-intsmc")


def test_a_panic_in_the_core_arrives_as_an_exception():
    with pytest.raises(quadctl.InternalError, match="deliberate panic"):
        quadctl._core._debug_panic()
    # The interpreter and the module are still usable afterwards.
    assert quadctl.simulate(S.replace(duration=0.1, disturbances=quadctl.Disturbances())).completed


SLOW = {"filter_wn": 80.0}
"""The paper's gains with the command filter slowed to pass the rate check at 100 Hz."""


def test_gains_unstable_at_the_rate_are_refused_naming_gain_limit_and_rate():
    s = S.replace(duration=1.0, rate_hz=100.0, substeps=4, disturbances=quadctl.Disturbances())
    with pytest.raises(
        quadctl.ParameterError,
        match=r"gains.filter_wn is too large for rate_hz = 100: .* = 1\.0000 must be below 0\.8284",
    ):
        quadctl.simulate(s)
    with pytest.raises(quadctl.ParameterError, match=r"gains.k_w is too large for rate_hz = 40: gain \* h = 2\.5"):
        quadctl.Controller("pd-intsmc", rate_hz=40.0, gains=quadctl.Gains(filter_wn=10.0))
    with pytest.raises(quadctl.ParameterError, match=r"gains.se3_kw is too large for rate_hz = 10: gain \* h = 4\.664"):
        quadctl.Controller("se3", rate_hz=10.0)


@pytest.mark.parametrize("backend", quadctl.BACKENDS)
def test_a_diverging_flight_ends_with_status_and_data(backend):
    """Too slow a control rate for the attitude gains (k_w h = 1, stable on its own, but not
    with the plant and the filter at 80 rad/s): the flight leaves the envelope after 0.18 s and
    stops there, with finite data up to then."""
    s = S.replace(duration=5.0, disturbances=quadctl.Disturbances(), rate_hz=100.0, substeps=4, gains=SLOW)
    r = quadctl.simulate(s, backend=backend)
    assert r.status == "diverged" and not r.completed
    assert 0 < r.t_end < 5.0 and r.t[-1] == r.t_end
    assert len(r.t) == len(r.state) == len(r.control) and len(r.t) < s.steps + 1
    assert np.isfinite(r.state).all() and np.isfinite(r.control).all()
    assert "left the flight envelope" in r.message or "non-finite" in r.message


def test_diverged_flights_agree_between_backends():
    s = S.replace(duration=5.0, disturbances=quadctl.Disturbances(), rate_hz=100.0, substeps=4, gains=SLOW)
    a = quadctl.simulate(s)
    b = quadctl.simulate(s, backend="reference")
    assert a.t_end == b.t_end == pytest.approx(0.18) and len(a.t) == len(b.t) == 19
    assert np.abs(a.state - b.state).max() < 1e-8
