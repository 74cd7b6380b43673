"""Scenario files: the shipped examples (paper-notes.md, "Scenarios"), the format and its errors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

import quadctl
from quadctl.errors import ParameterError, ScenarioError
from quadctl.model.params import Gains, QuadParams
from quadctl.model.scenario import Axis, Disturbances, Harmonic, Noise, Scenario, Waypoints
from quadctl.model.scenario_files import (
    builtin_scenario,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    scenario_to_toml,
)

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "python" / "quadctl" / "scenarios"

# Example 4.1's steps, in CHANNELS order x, y, z, phi, theta, psi (used by all three examples).
PAPER_MAGNITUDE = (5.0, 5.0, 5.0, 5.0, 5.0, 5.0)
PAPER_ONSET = (5.0, 15.0, 25.0, 10.0, 20.0, 30.0)
ZERO3 = (0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# The shipped scenarios
# ---------------------------------------------------------------------------------------------


def test_builtin_list_has_the_paper_examples_and_the_real_vehicles_with_descriptions():
    listing = builtin_scenarios()
    assert list(listing) == sorted(listing)
    assert {"paper-4.1", "paper-4.2", "paper-4.3"} <= set(listing)
    real = {"crazyflie-helix", "crazyflie-payload", "hummingbird-helix", "hummingbird-wind", "hummingbird-noise-1h"}
    assert real <= set(listing)
    for name, description in listing.items():
        assert isinstance(description, str) and description
        assert "\n" not in description
        if name.startswith("paper-"):
            assert description.startswith(f"Example {name[len('paper-') :]}")


def test_builtin_files_are_package_data_in_the_scenarios_folder():
    # The build ships every python/quadctl/scenarios/*.toml; the listing is exactly those files.
    on_disk = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
    assert on_disk == sorted(builtin_scenarios())


@pytest.mark.parametrize("name", ["paper-4.1", "paper-4.2", "paper-4.3"])
def test_builtin_common_values(name):
    s = builtin_scenario(name)
    assert isinstance(s, Scenario)
    assert s.name == name
    assert s.rate_hz == 1000.0
    assert s.substeps == 1
    assert s.uncertainty is True
    assert s.disturbances.magnitude == PAPER_MAGNITUDE
    assert s.disturbances.onset == PAPER_ONSET
    # Table 1 and the paper's gains (which are also the defaults).
    assert s.params == QuadParams()
    assert (s.params.m, s.params.g, s.params.d) == (0.74, 9.81, 0.2)
    assert (s.params.ixx, s.params.iyy, s.params.izz) == (0.004, 0.004, 0.0084)
    assert s.gains == Gains()
    g = s.gains
    assert (g.lam, g.kv, g.adapt, g.sigma) == (3.0, 15.0, 100.0, 5.0)
    assert g.centers == (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)
    assert (g.k_w, g.rho_w, g.a_w, g.k_n, g.rho_n, g.a_n) == (100.0, 5.0, 500.0, 20.0, 25.0, 10.0)
    # The velocities and Euler-angle rates start at zero.
    assert s.initial_state[6:] == (0.0,) * 6


def test_paper_4_1_circle():
    s = builtin_scenario("paper-4.1")
    assert s.duration == 40.0
    assert s.initial_state[:3] == (0.45, 0.05, 0.45)
    assert s.initial_state[3:6] == (0.1, 0.1, 0.1)
    assert s.noise is None
    traj = s.trajectory
    assert isinstance(traj, Harmonic)
    assert traj.omega == math.pi / 20
    assert traj.x == Axis(a=0.5)
    assert traj.y == Axis(b=0.5)
    assert traj.z == Axis(offset=3.0, a=-2.0)
    assert traj.psi == Axis(b=1.0)


def test_paper_4_2_line_stretches():
    s = builtin_scenario("paper-4.2")
    assert s.initial_state[:3] == (-0.46, 0.46, 0.02)
    assert s.initial_state[3:6] == (0.0, 0.0, 0.1)
    assert s.noise == Noise(sd=(1.0,) * 6, seed=42)
    traj = s.trajectory
    assert isinstance(traj, Waypoints)
    assert traj.points == (
        (-0.46, 0.46, 0.02, 0.0),
        (-0.5, 0.5, 1.0, 0.0),
        (0.5, 0.5, 1.0, 0.0),
        (0.5, -0.5, 1.5, 0.0),
        (-0.5, -0.5, 1.5, 0.0),
        (-0.5, 0.5, 1.0, 0.0),
        (0.0, 0.0, 1.0, 0.0),
        (0.0, 0.0, 0.5, 0.0),
    )
    assert traj.durations == (5.0, 6.0, 6.0, 6.0, 6.0, 6.0, 5.0)
    # Starts at xi_0, psi constant, every segment a straight stretch of several seconds.
    assert traj.points[0][:3] == s.initial_state[:3]
    assert len({p[3] for p in traj.points}) == 1
    assert min(traj.durations) >= 5.0
    end = sum(traj.durations)
    assert 40.0 <= end <= s.duration <= 50.0
    assert max(s.disturbances.onset) < end


def test_paper_4_3_helix():
    s = builtin_scenario("paper-4.3")
    assert s.duration == 45.0
    assert s.duration >= 40.0 and s.duration > max(s.disturbances.onset) + 10.0
    assert s.initial_state[:3] == (0.5, 0.0, 1.0)
    assert s.initial_state[3:6] == (0.0, 0.0, 0.5)
    assert s.noise is None
    traj = s.trajectory
    assert isinstance(traj, Harmonic)
    assert traj.omega == 0.5
    assert traj.x == Axis(a=0.5)
    assert traj.y == Axis(b=0.5)
    assert traj.z == Axis(offset=1.0, rate=0.1)
    assert traj.psi == Axis(offset=math.pi / 3)


def test_unknown_builtin_name():
    with pytest.raises(ScenarioError, match=r"paper-4\.4.*available: .*paper-4\.1, paper-4\.2, paper-4\.3"):
        builtin_scenario("paper-4.4")


@pytest.mark.parametrize("name", ["paper-4.1", "paper-4.2", "paper-4.3"])
def test_builtin_copied_to_a_user_file_loads_equal(tmp_path, name):
    text = (SCENARIO_DIR / f"{name}.toml").read_text(encoding="utf-8")
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    assert load_scenario(path) == builtin_scenario(name)
    assert load_scenario(str(path)) == builtin_scenario(name)


# ---------------------------------------------------------------------------------------------
# The format: defaults and a round trip
# ---------------------------------------------------------------------------------------------

FULL_FILE = """\
name = "my-flight"
description = "A user's own flight"
duration = 12          # an integer where a number goes is fine
rate_hz = 500
substeps = 4
uncertainty = false

[initial_state]
position = [1, 2, 3]
attitude = [0.1, -0.2, 0.3]
velocity = [0.5, 0.0, -0.5]
attitude_rate = [0.01, 0.02, 0.03]

[trajectory]
kind = "waypoints"
points = [[1, 2, 3, 0.3], [2, 2, 3, 0.3], [2, 3, 4, 0.0]]
durations = [4, 6.5]

[disturbances]
x = { magnitude = -2.5, onset = 1.5 }
[disturbances.psi]
magnitude = 0.25
onset = 12

[noise]
sd = [0.1, 0.2, 0.3, 0.01, 0.02, 0.03]
seed = 7

[params]
m = 1.2
izz = 0.01

[gains]
kv = 10
centers = [-3, -2, -1, 0, 1, 2, 3]
"""

FULL_EXPECTED = Scenario(
    name="my-flight",
    description="A user's own flight",
    trajectory=Waypoints(points=((1, 2, 3, 0.3), (2, 2, 3, 0.3), (2, 3, 4, 0.0)), durations=(4, 6.5)),
    initial_state=(1, 2, 3, 0.1, -0.2, 0.3, 0.5, 0.0, -0.5, 0.01, 0.02, 0.03),
    duration=12.0,
    params=QuadParams(m=1.2, izz=0.01),
    gains=Gains(kv=10.0, centers=(-3, -2, -1, 0, 1, 2, 3)),
    disturbances=Disturbances(magnitude=(-2.5, 0, 0, 0, 0, 0.25), onset=(1.5, 0, 0, 0, 0, 12)),
    uncertainty=False,
    noise=Noise(sd=(0.1, 0.2, 0.3, 0.01, 0.02, 0.03), seed=7),
    rate_hz=500.0,
    substeps=4,
)


def test_round_trip_full_file(tmp_path):
    path = tmp_path / "flight.toml"
    path.write_text(FULL_FILE, encoding="utf-8")
    assert load_scenario(path) == FULL_EXPECTED


def test_minimal_file_takes_the_documented_defaults(tmp_path):
    path = tmp_path / "hover-test.toml"
    path.write_text(
        """
duration = 5.0
[initial_state]
position = [0, 0, 1]
attitude = [0, 0, 0]
[trajectory]
kind = "harmonic"
omega = 1.0
z = { offset = 1.0 }
""",
        encoding="utf-8",
    )
    s = load_scenario(path)
    assert s == Scenario(
        name="hover-test",  # the file name without .toml
        trajectory=Harmonic(omega=1.0, z=Axis(offset=1.0)),
        initial_state=(0, 0, 1) + (0.0,) * 9,
        duration=5.0,
    )
    assert s.description == ""
    assert (s.rate_hz, s.substeps, s.uncertainty, s.noise) == (1000.0, 1, True, None)
    assert s.disturbances == Disturbances()
    # No [gains]: the gain rule, which on the paper's vehicle is the paper's gains for every controller.
    assert s.params == QuadParams() and s.gains == quadctl.GainRule()
    assert all(s.gains_for(c) == Gains() for c in quadctl.CONTROLLERS)


def test_noise_single_sd_applies_to_all_channels_and_seed_defaults_to_zero():
    s = parse_scenario(BASE.replace("[params]", "[noise]\nsd = 0.5\n\n[params]"))
    assert s.noise == Noise(sd=(0.5,) * 6, seed=0)


def test_disturbance_onset_defaults_to_zero():
    s = parse_scenario(BASE.replace("x = { magnitude = 5.0, onset = 5.0 }", "x = { magnitude = 5.0 }"))
    assert s.disturbances.onset[0] == 0.0 and s.disturbances.magnitude[0] == 5.0


def test_written_toml_loads_to_an_equal_scenario(tmp_path):
    odd = FULL_EXPECTED.replace(
        description='quotes " and \\ backslash\ttab, unicode \u00e9\u03c8',
        trajectory=Harmonic(omega=math.pi / 7, x=Axis(0.1, 0.2, 0.3, 0.4), psi=Axis(offset=1e-300)),
        gains={"adapt": 1e6, "hinf_wu": 0.3},
        noise=None,
    )
    for s in [odd, FULL_EXPECTED] + [builtin_scenario(n) for n in builtin_scenarios()]:
        path = tmp_path / "written.toml"
        path.write_text(scenario_to_toml(s), encoding="utf-8")
        assert load_scenario(path) == s


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ParameterError) and issubclass(ScenarioError, ValueError)


def test_missing_file_names_the_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"nowhere\.toml"):
        load_scenario(tmp_path / "nowhere.toml")


# ---------------------------------------------------------------------------------------------
# Bad files: each raises ScenarioError naming the file and the key
# ---------------------------------------------------------------------------------------------

BASE = """\
name = "base"
duration = 40.0
rate_hz = 1000.0
substeps = 1
uncertainty = true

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
psi = { magnitude = 5.0, onset = 30.0 }

[params]
m = 0.74

[gains]
kv = 15.0
"""

WAYPOINTS = """[trajectory]
kind = "waypoints"
points = [[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 1, 0]]
durations = [5.0, 5.0]
"""

HARMONIC = """[trajectory]
kind = "harmonic"
omega = 0.15707963267948966
x = { a = 0.5 }
y = { b = 0.5 }
"""


def _edit(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new)


def _waypoints(old: str, new: str) -> str:
    assert old in WAYPOINTS
    return BASE.replace(HARMONIC, WAYPOINTS.replace(old, new))


BAD_FILES = [
    ("unknown top-level key", _edit('name = "base"', 'name = "base"\ncolour = "red"'), "unknown key colour"),
    ("misspelt top-level key", _edit("duration = 40.0", "duration = 40.0\nrate = 5"), "did you mean 'rate_hz'"),
    ("unknown nested key", _edit("onset = 5.0 }", "onsett = 5.0 }"), "unknown key disturbances.x.onsett"),
    (
        "unknown disturbance channel",
        _edit("psi = { magnitude = 5.0, onset = 30.0 }", "yaw = { magnitude = 5.0 }"),
        "unknown key disturbances.yaw",
    ),
    ("unknown axis key", _edit("x = { a = 0.5 }", "x = { amplitude = 0.5 }"), "unknown key trajectory.x.amplitude"),
    ("unknown gain name", _edit("kv = 15.0", "kp = 15.0"), "unknown key gains.kp"),
    ("unknown param name", _edit("m = 0.74", "mass = 0.74"), "unknown key params.mass"),
    (
        "harmonic key in waypoints",
        _waypoints("durations = [5.0, 5.0]", "durations = [5.0, 5.0]\nomega = 1.0"),
        "unknown key trajectory.omega",
    ),
    (
        "initial state key",
        _edit("attitude = [0.1, 0.1, 0.1]", "attitude = [0.1, 0.1, 0.1]\nangular_velocity = [0, 0, 0]"),
        "unknown key initial_state.angular_velocity",
    ),
    ("missing duration", _edit("duration = 40.0\n", ""), "duration is missing"),
    (
        "missing initial_state",
        _edit("[initial_state]\nposition = [0.45, 0.05, 0.45]\nattitude = [0.1, 0.1, 0.1]\n", ""),
        "initial_state is missing",
    ),
    ("missing attitude", _edit("attitude = [0.1, 0.1, 0.1]\n", ""), "initial_state.attitude is missing"),
    ("missing trajectory", _edit(HARMONIC, ""), "trajectory is missing"),
    ("missing trajectory kind", _edit('kind = "harmonic"\n', ""), "trajectory.kind is missing"),
    ("missing omega", _edit("omega = 0.15707963267948966\n", ""), "trajectory.omega is missing"),
    ("missing waypoint durations", _waypoints("durations = [5.0, 5.0]\n", ""), "trajectory.durations is missing"),
    (
        "missing disturbance magnitude",
        _edit("x = { magnitude = 5.0, onset = 5.0 }", "x = { onset = 5.0 }"),
        "disturbances.x.magnitude is missing",
    ),
    ("missing noise sd", _edit("[params]", "[noise]\nseed = 3\n\n[params]"), "noise.sd is missing"),
    ("string for mass", _edit("m = 0.74", 'm = "heavy"'), 'params.m = "heavy"'),
    ("string for duration", _edit("duration = 40.0", 'duration = "40 s"'), 'duration = "40 s" must be a number'),
    ("bool for rate", _edit("rate_hz = 1000.0", "rate_hz = true"), "rate_hz = true must be a number"),
    ("bool for gain", _edit("kv = 15.0", "kv = false"), "gains.kv = false"),
    ("float for substeps", _edit("substeps = 1", "substeps = 1.5"), "substeps = 1.5 must be an integer"),
    ("whole float for substeps", _edit("substeps = 1", "substeps = 2.0"), "substeps = 2.0 must be an integer"),
    ("number for uncertainty", _edit("uncertainty = true", "uncertainty = 1"), "uncertainty = 1 must be true or false"),
    ("number for name", _edit('name = "base"', "name = 4.1"), "name = 4.1 must be a string"),
    (
        "string in a vector",
        _edit("attitude = [0.1, 0.1, 0.1]", 'attitude = [0.1, 0.1, "0.1"]'),
        "initial_state.attitude[2]",
    ),
    (
        "table where a number goes",
        _edit("omega = 0.15707963267948966", "omega = { value = 1.0 }"),
        "trajectory.omega = {...} must be a number",
    ),
    (
        "disturbance not a table",
        _edit("x = { magnitude = 5.0, onset = 5.0 }", "x = 5.0"),
        "disturbances.x must be a table",
    ),
    (
        "negative mass",
        _edit("m = 0.74", "m = -0.74"),
        "params.m = -0.74 is invalid: QuadParams.m must be finite and > 0",
    ),
    ("zero inertia", _edit("m = 0.74", "ixx = 0"), "params.ixx = 0"),
    ("zero rate_hz", _edit("rate_hz = 1000.0", "rate_hz = 0"), "rate_hz = 0 must be finite and > 0"),
    ("negative duration", _edit("duration = 40.0", "duration = -1"), "duration = -1 must be finite and > 0"),
    ("zero substeps", _edit("substeps = 1", "substeps = 0"), "substeps = 0 must be an integer in [1, 1000]"),
    ("too many samples", _edit("rate_hz = 1000.0", "rate_hz = 1e7"), "duration * rate_hz"),
    (
        "onset beyond duration",
        _edit("onset = 5.0 }", "onset = 50 }"),
        "disturbances.x.onset = 50 must be at most the duration (40 s)",
    ),
    (
        "negative onset",
        _edit("onset = 30.0 }", "onset = -1.0 }"),
        "disturbances.psi.onset = -1 must be finite and >= 0 s",
    ),
    (
        "wrong vector length",
        _edit("position = [0.45, 0.05, 0.45]", "position = [0.45, 0.05]"),
        "initial_state.position = [0.45, 0.05] must have 3 values, got 2",
    ),
    (
        "vector is a number",
        _edit("position = [0.45, 0.05, 0.45]", "position = 0.45"),
        "initial_state.position = 0.45 must be an array",
    ),
    (
        "attitude outside the envelope",
        _edit("attitude = [0.1, 0.1, 0.1]", "attitude = [1.6, 0.1, 0.1]"),
        "initial_state.attitude",
    ),
    ("unknown trajectory kind", _edit('kind = "harmonic"', 'kind = "spline"'), 'trajectory.kind = "spline"'),
    (
        "waypoints with mismatched durations",
        _waypoints("durations = [5.0, 5.0]", "durations = [5.0]"),
        "trajectory.durations = [5] must have 2 values (one per segment), got 1",
    ),
    ("waypoint of 3 values", _waypoints("[0, 0, 1, 0]", "[0, 0, 1]"), "trajectory.points[1] = [0, 0, 1] must have 4"),
    (
        "single waypoint",
        _waypoints(
            "points = [[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 1, 0]]\ndurations = [5.0, 5.0]",
            "points = [[0, 0, 0, 0]]\ndurations = []",
        ),
        "trajectory.points = [[0, 0, 0, 0]] must have between 2 and 33 points, got 1",
    ),
    (
        "zero segment duration",
        _waypoints("durations = [5.0, 5.0]", "durations = [5.0, 0.0]"),
        "trajectory.durations[1] = 0 must be finite and > 0",
    ),
    (
        "noise sd negative",
        _edit("[params]", "[noise]\nsd = [1, 1, 1, -1, 1, 1]\n\n[params]"),
        "noise.sd[3] = -1 must be finite and >= 0",
    ),
    (
        "noise sd single negative",
        _edit("[params]", "[noise]\nsd = -0.5\n\n[params]"),
        "noise.sd = -0.5 must be finite and >= 0",
    ),
    (
        "noise sd wrong length",
        _edit("[params]", "[noise]\nsd = [1, 1, 1]\n\n[params]"),
        "noise.sd = [1, 1, 1] must have 6",
    ),
    (
        "noise seed negative",
        _edit("[params]", "[noise]\nsd = 1.0\nseed = -3\n\n[params]"),
        "noise.seed = -3 must be in [0, 2^64)",
    ),
    (
        "noise seed float",
        _edit("[params]", "[noise]\nsd = 1.0\nseed = 1.5\n\n[params]"),
        "noise.seed = 1.5 must be an integer",
    ),
    ("centers wrong length", _edit("kv = 15.0", "centers = [0, 1]"), "gains.centers = [0, 1] is invalid"),
    ("TOML syntax error", _edit("duration = 40.0", "duration = = 40.0"), "invalid TOML"),
    ("TOML duplicate key", _edit("rate_hz = 1000.0", "rate_hz = 1000.0\nrate_hz = 500.0"), "invalid TOML"),
]


@pytest.mark.parametrize("text, expected", [(t, e) for _, t, e in BAD_FILES], ids=[row[0] for row in BAD_FILES])
def test_bad_file_raises_scenario_error_naming_file_and_key(tmp_path, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert expected in message, message


def test_bad_table_has_enough_rows_and_the_base_is_good(tmp_path):
    assert len(BAD_FILES) >= 12
    assert parse_scenario(BASE).name == "base"
    assert parse_scenario(_waypoints("durations", "durations")).trajectory.kind == "waypoints"


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('description = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"latin1\.toml"):
        load_scenario(path)


def test_the_full_example_of_the_docs_loads():
    docs = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    section = docs.split("### A full example", 1)[1]
    example = section.split("```toml\n", 1)[1].split("```", 1)[0]
    s = parse_scenario(example, "scenarios.md")
    assert s.name == "my-flight"
    assert isinstance(s.trajectory, Waypoints) and len(s.trajectory.durations) == 4
    assert s.params == QuadParams(m=0.9) and s.gains == Gains(kv=12.0)
    assert s.noise == Noise(sd=(0.2, 0.2, 0.2, 0.05, 0.05, 0.05), seed=1)


# ---------------------------------------------------------------------------------------------
# Vehicles, air and sensors
# ---------------------------------------------------------------------------------------------

VEHICLE_BASE = BASE.replace("[params]\nm = 0.74\n", "").replace("uncertainty = true", "uncertainty = false")


def _vehicle(extra: str) -> str:
    return VEHICLE_BASE.replace("[disturbances]", extra + "\n[disturbances]").replace(
        "rate_hz = 1000.0", "rate_hz = 500.0"
    )


def test_a_vehicle_preset_with_overrides_payload_air_and_sensors():
    text = _vehicle(
        """
[vehicle]
preset = "hummingbird"
payload = 0.1
[vehicle.params]
m = 0.55
[vehicle.actuators]
omega_min = 100.0
motor_tau = 0.01

[air]
drag = [0.2, 0.2, 0.1]
[air.wind]
mean = [3.0, 1.5, 0.0]
gust_sd = [1.0, 1.0, 0.3]
gust_time = 2.0
seed = 7

[sensors]
position = [0.01, 0.01, 0.02]
attitude_rate = [0.001, 0.001, 0.001]
seed = 3
delay = true
"""
    )
    s = parse_scenario(text)
    hb = quadctl.vehicle("hummingbird")
    assert s.vehicle_name == "hummingbird" and s.payload == 0.1
    assert s.params == dataclasses.replace(hb.params, m=0.55)
    assert s.actuators == dataclasses.replace(hb.actuators, omega_min=100.0, motor_tau=0.01)
    assert s.drag == (0.2, 0.2, 0.1)
    assert s.wind == quadctl.Wind(mean=(3.0, 1.5, 0.0), gust_sd=(1.0, 1.0, 0.3), gust_time=2.0, seed=7)
    assert s.sensors.noise_sd == (0.01, 0.01, 0.02) + (0.0,) * 6 + (0.001,) * 3
    assert (s.sensors.seed, s.sensors.delay) == (3, True)
    assert parse_scenario(scenario_to_toml(s)) == s


CF = '[vehicle]\npreset = "crazyflie"\n'
CF_ACT = CF + "[vehicle.actuators]\n"


def test_an_inline_vehicle_and_an_ideal_one():
    inline = '[vehicle]\nname = "mine"\n[vehicle.params]\nm = 1.5\n'
    s = parse_scenario(_vehicle(inline + '[vehicle.actuators]\nomega_max = 900.0\nlayout = "x"\n'))
    assert (s.vehicle_name, s.params.m, s.actuators) == ("mine", 1.5, quadctl.Actuators(omega_max=900.0, layout="x"))
    ideal = parse_scenario(_vehicle(CF + "actuators = false\n"))
    assert ideal.actuators is None and ideal.params == quadctl.vehicle("crazyflie").params
    assert parse_scenario(scenario_to_toml(ideal)) == ideal


@pytest.mark.parametrize("name", sorted(set(builtin_scenarios()) - {"paper-4.1", "paper-4.2", "paper-4.3"}))
def test_real_vehicle_scenarios_round_trip(name):
    s = builtin_scenario(name)
    assert s.actuators is not None and s.rate_hz == 500.0
    assert parse_scenario(scenario_to_toml(s)) == s


BAD_VEHICLES = [
    (
        "unknown preset",
        '[vehicle]\npreset = "blimp"\n',
        "vehicle.preset = \"blimp\" must be one of paper, crazyflie, hummingbird, px4-sih, x500, got 'blimp'",
    ),
    (
        "params beside vehicle",
        CF + "[params]\nm = 1.0\n",
        "params cannot stand beside [vehicle]",
    ),
    (
        "negative payload",
        CF + "payload = -0.01\n",
        "vehicle.payload = -0.01 must be finite and >= 0 kg",
    ),
    ("unknown vehicle key", CF + "mass = 1.0\n", "unknown key vehicle.mass"),
    (
        "actuators need omega_max",
        "[vehicle]\n[vehicle.actuators]\nmotor_tau = 0.01\n",
        "vehicle.actuators.omega_max is missing",
    ),
    (
        "bad layout",
        CF_ACT + 'layout = "h"\n',
        "Actuators.layout must be one of",
    ),
    (
        "omega_min above max",
        CF_ACT + "omega_min = 3000.0\n",
        "omega_min must be in",
    ),
    (
        "motor lag too fast",
        CF_ACT + "motor_tau = 1e-4\n",
        "raise substeps",
    ),
    ("wind without drag", "[air]\n[air.wind]\nmean = [1.0, 0.0, 0.0]\n", "air.wind acts through drag"),
    ("negative drag", "[air]\ndrag = [0.1, -0.1, 0.0]\n", "air.drag = [0.1, -0.1, 0] must be finite and >= 0 N s/m"),
    (
        "bad gust time",
        "[air]\ndrag = [0.1, 0.1, 0.1]\n[air.wind]\ngust_time = 0.0\n",
        "air.wind.gust_time = 0 must be finite and > 0",
    ),
    (
        "negative sensor noise",
        "[sensors]\nposition = [0.1, -0.1, 0.0]\n",
        "sensors.position[1] = -0.1 must be finite and >= 0",
    ),
    ("sensor delay not a bool", "[sensors]\ndelay = 1\n", "sensors.delay = 1 must be true or false"),
]


@pytest.mark.parametrize("extra, expected", [(t, e) for _, t, e in BAD_VEHICLES], ids=[r[0] for r in BAD_VEHICLES])
def test_bad_vehicle_air_and_sensors_name_the_key(extra, expected):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_vehicle(extra), source="v.toml")
    assert str(info.value).startswith("v.toml: ") and expected in str(info.value), str(info.value)
