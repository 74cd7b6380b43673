"""Property-based tests of the Python API and the TOML loader (Hypothesis).

- The loader, fed random documents (the schema's keys, misspelt keys, every TOML type, NaN,
  infinities, huge numbers), returns a valid :class:`Scenario` or raises
  :class:`ScenarioError`, never another exception; what it returns writes back to TOML that
  loads to an equal scenario.
- :meth:`Controller.update` with random inputs returns four finite numbers or raises
  ``ValueError``.
- Random scenarios are refused with a ``ParameterError`` or fly to a status with finite data;
  random sweeps make every run a row.

Under CI (``CI`` set) the examples are derandomized, so a run is reproducible; locally they
are random and Hypothesis remembers failures in ``.hypothesis/``.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

import quadctl
from quadctl import ParameterError, ScenarioError

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

CI = bool(os.environ.get("CI"))


def _settings(examples: int):
    return settings(
        max_examples=examples,
        deadline=None,
        derandomize=CI,
        database=None if CI else hypothesis.database.DirectoryBasedExampleDatabase(".hypothesis/examples"),
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


# --- Values --------------------------------------------------------------------------------

HOSTILE = st.sampled_from([0.0, -0.0, -1.0, math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 2.0**63])


def number(lo: float, hi: float, ordinary: int = 3):
    """Usually an ordinary number in [lo, hi]; otherwise an integer, a hostile float or a wrong
    type. Each level of ``ordinary`` halves, roughly, the share of the odd values."""
    if math.ceil(lo) <= math.floor(hi):
        integers = st.integers(int(math.ceil(lo)), int(math.floor(hi)))
    else:
        integers = st.nothing()
    odd = st.one_of(integers, HOSTILE, st.sampled_from(["1.0", True, [1.0], {"a": 1}]))
    for _ in range(ordinary):
        odd = st.one_of(st.floats(lo, hi, allow_nan=False), odd)
    return odd


def vector(n: int, lo: float, hi: float, ordinary: int = 3):
    return st.one_of(
        *[st.lists(number(lo, hi, ordinary + 2), min_size=n, max_size=n)] * ordinary,
        st.lists(number(lo, hi), min_size=0, max_size=n + 2),
        number(lo, hi),
    )


def maybe(strategy):
    """A key that is usually present."""
    return st.one_of(strategy, strategy, strategy, st.just(None))


def table(fields: dict, extra_keys=("kp", "mass", "Duration", "")):
    """A dict with (usually) the given keys, sometimes an unknown one."""

    @st.composite
    def build(draw):
        out = {}
        for key, strategy in fields.items():
            value = draw(maybe(strategy))
            if value is not None:
                out[key] = value
        if draw(st.integers(0, 9)) == 0:
            out[draw(st.sampled_from(extra_keys))] = draw(number(-1, 1))
        return out

    return build()


AXIS = table({"offset": number(-3, 3), "rate": number(-0.2, 0.2), "a": number(-2, 2), "b": number(-2, 2)})
HARMONIC = table({"kind": st.just("harmonic"), "omega": number(-1, 1), "x": AXIS, "y": AXIS, "z": AXIS, "psi": AXIS})
WAYPOINTS = table(
    {
        "kind": st.sampled_from(["waypoints", "waypoints", "spline"]),
        "points": st.lists(vector(4, -3, 3), min_size=0, max_size=5),
        "durations": vector(3, -1, 10),
    }
)
CHANNEL = table({"magnitude": number(-10, 10), "onset": number(-1, 60)})
DOCUMENT = table(
    {
        "name": st.text(max_size=12),
        "description": st.text(max_size=30),
        "duration": number(-1, 60),
        "rate_hz": number(-10, 5000),
        "substeps": st.one_of(st.integers(-2, 1200), number(0, 3)),
        "uncertainty": st.one_of(st.booleans(), st.booleans(), number(0, 1)),
        "initial_state": table(
            {
                "position": vector(3, -2, 2),
                "attitude": vector(3, -2, 2),
                "velocity": vector(3, -1, 1),
                "attitude_rate": vector(3, -1, 1),
            }
        ),
        "trajectory": st.one_of(HARMONIC, WAYPOINTS, number(0, 1)),
        "disturbances": table({c: CHANNEL for c in ("x", "y", "z", "phi", "theta", "psi")}),
        "noise": table({"sd": st.one_of(number(-1, 3), vector(6, -1, 3)), "seed": st.integers(-5, 2**64)}),
        "params": table({"m": number(-1, 3), "ixx": number(-0.01, 0.01), "g": number(0, 20)}),
        "gains": table({"kv": number(-1, 30), "centers": vector(7, -2, 2), "filter_wn": number(0, 300)}),
    }
)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(doc: dict, prefix: str = "") -> str:
    """A document as TOML text: plain keys first, then each sub-table as a ``[section]``."""
    lines, sections = [], []
    for key, value in doc.items():
        if isinstance(value, dict):
            sections.append((key, value))
        else:
            lines.append(f"{json.dumps(key)} = {toml_value(value)}")
    text = "\n".join(lines) + "\n"
    for key, value in sections:
        name = f"{prefix}.{json.dumps(key)}" if prefix else json.dumps(key)
        text += f"\n[{name}]\n" + to_toml(value, name)
    return text


LEAVES = st.one_of(HOSTILE, st.sampled_from(["x", True, [], {}, [1.0, "a"], 2**64, -1, 0]))


@st.composite
def near_valid_document(draw):
    """A shipped scenario, re-timed, as a TOML document with 0 to 3 mutations: a key removed,
    a value replaced by a hostile one or a wrong type, an unknown key added."""
    from quadctl.model.scenario_files import scenario_to_toml, tomllib

    base = quadctl.scenario(draw(st.sampled_from(["paper-4.1", "paper-4.2", "paper-4.3"])))
    base = base.replace(
        duration=draw(st.floats(0.01, 60)), rate_hz=draw(st.floats(100, 5000)), disturbances=quadctl.Disturbances()
    )
    doc = tomllib.loads(scenario_to_toml(base))
    for _ in range(draw(st.integers(0, 3))):
        path, parent, node = [], None, doc
        while isinstance(node, dict) and node and (not path or draw(st.booleans())):
            key = draw(st.sampled_from(sorted(node)))
            path.append(key)
            parent, node = node, node[key]
        action = draw(st.sampled_from(["delete", "replace", "extra"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "replace":
            parent[path[-1]] = draw(LEAVES)
        else:
            parent[draw(st.sampled_from(["mass", "kv2", "omega", "x"]))] = draw(LEAVES)
    return doc


# --- The TOML loader -----------------------------------------------------------------------


@_settings(400)
@given(st.one_of(DOCUMENT, near_valid_document()))
def test_the_loader_returns_a_scenario_or_a_scenario_error(doc):
    from quadctl.model.scenario_files import parse_scenario, scenario_to_toml

    try:
        s = parse_scenario(to_toml(doc), "random.toml")
    except ScenarioError as e:
        assert str(e).startswith("random.toml: "), e
        hypothesis.event("ScenarioError")
        return
    hypothesis.event("Scenario")
    assert isinstance(s, quadctl.Scenario)
    assert parse_scenario(scenario_to_toml(s)) == s
    assert all(math.isfinite(v) for v in s.initial_state) and 1 <= s.steps <= quadctl.Scenario.MAX_SAMPLES


@_settings(200)
@given(st.text(max_size=200))
def test_any_text_is_a_scenario_error_or_a_scenario(text):
    from quadctl.model.scenario_files import parse_scenario

    try:
        parse_scenario(text, "text.toml")
    except ScenarioError:
        pass


# --- The controller ------------------------------------------------------------------------

FLOATS = st.one_of(st.floats(-5, 5), st.floats(-1e6, 1e6), st.floats(-1e300, 1e300))


@st.composite
def update_inputs(draw):
    """``(t, state, setpoint)`` of finite values, one of which is made NaN, infinite or huge a
    third of the time."""
    values = draw(st.lists(FLOATS, min_size=25, max_size=25))
    if draw(st.integers(0, 2)) == 0:
        values[draw(st.integers(0, 24))] = draw(HOSTILE)
    return values[0], values[1:13], values[13:]


@_settings(300)
@given(st.sampled_from(quadctl.CONTROLLERS), st.lists(update_inputs(), min_size=1, max_size=8))
def test_controller_updates_are_finite_or_value_errors(name, calls):
    c = quadctl.Controller(name)
    for t, state, sp in calls:
        try:
            u = c.update(t, np.array(state), np.array(sp))
        except ValueError as e:
            assert "Controller.update: " in str(e) and "the controller is unchanged" in str(e)
            hypothesis.event("ValueError")
            continue
        hypothesis.event("finite output")
        assert u.shape == (4,) and np.isfinite(u).all()
        assert all(math.isfinite(v) for v in [t, *state, *sp])


# --- Scenarios and sweeps ------------------------------------------------------------------

BASE = quadctl.scenario("paper-4.1")


@st.composite
def scenario_changes(draw, odd: bool):
    """Changes to a short paper-4.1: with ``odd``, values of any kind (most scenarios are then
    refused); without, valid values over wide ranges (gains up to 10^5, tiny inertias), which
    fly and often diverge."""
    if odd:
        num = lambda lo, hi: number(lo, hi, 6)  # noqa: E731
    else:
        num = lambda lo, hi: st.floats(lo, hi)  # noqa: E731
    changes = {}
    if draw(st.booleans()):
        changes["params"] = {"m": draw(num(0.05, 5)), "ixx": draw(num(1e-5, 0.05)), "izz": draw(num(1e-5, 0.05))}
    if draw(st.booleans()):
        changes["gains"] = {
            "kv": draw(num(0.1, 1e3)),
            "adapt": draw(num(0.1, 1e5)),
            "k_w": draw(num(0.1, 1e4)),
            "sigma": draw(num(0.01, 50)),
        }
    if draw(st.booleans()):
        changes["initial_state"] = draw(st.lists(num(-1.4, 1.4), min_size=12, max_size=12))
    if draw(st.booleans()):
        changes["trajectory"] = quadctl.Harmonic(
            omega=draw(st.floats(-20, 20)), x=quadctl.Axis(a=draw(st.floats(-2, 2)))
        )
    if draw(st.booleans()):
        changes["noise"] = quadctl.Noise(sd=(draw(st.floats(0, 50)),) * 6, seed=draw(st.integers(0, 2**63)))
    changes["rate_hz"] = draw(num(50, 2000))
    changes["substeps"] = draw(st.integers(0, 1001) if odd else st.integers(1, 4))
    changes["duration"] = draw(num(0.01, 0.2))
    changes["disturbances"] = quadctl.Disturbances()
    return changes


def _fly_and_check(s: quadctl.Scenario, controller: str, record) -> None:
    try:
        r = quadctl.simulate(s, controller=controller, record=record)
    except ParameterError as e:
        # Gains unstable at the drawn rate are refused before anything flies.
        assert "is too large for rate_hz" in str(e), str(e)
        hypothesis.event("refused: gains too fast for the rate")
        return
    hypothesis.event(r.status)
    assert r.status in ("completed", "diverged", "faulted"), r.message
    assert len(r.t) <= s.steps + 1 and np.isfinite(r.state).all() and np.isfinite(r.control).all()
    if r.status == "completed":
        assert r.t_end == pytest.approx(s.steps * s.period) and r.message == ""
    else:
        assert r.message


RECORD = st.sampled_from(["full", 7, "metrics"])


@_settings(80)
@given(scenario_changes(odd=True), st.sampled_from(quadctl.CONTROLLERS), RECORD)
def test_scenarios_are_refused_or_fly_to_a_status(changes, controller, record):
    try:
        s = BASE.replace(**changes)
    except ParameterError as e:
        hypothesis.event("refused: " + str(e).split(" ")[0])
        return
    _fly_and_check(s, controller, record)


@_settings(100)
@given(scenario_changes(odd=False), st.sampled_from(quadctl.CONTROLLERS), RECORD)
def test_valid_scenarios_fly_to_a_status_with_finite_data(changes, controller, record):
    _fly_and_check(BASE.replace(**changes), controller, record)


VARY_NAMES = st.sampled_from(
    ["params.m", "params.ixx", "gains.kv", "gains.sigma", "disturbances.onset.x", "initial_state.phi", "duration"]
)
SPECS = st.one_of(
    st.tuples(st.just("uniform"), st.floats(-1, 1), st.floats(-1, 2)),
    st.tuples(st.just("normal"), st.floats(-1, 1), st.floats(0, 1)),
    st.floats(-1, 2),
)


@_settings(40)
@given(st.dictionaries(VARY_NAMES, SPECS, max_size=3), st.integers(0, 2**63 - 1))
def test_every_run_of_a_random_sweep_is_a_row(vary, seed):
    s = BASE.replace(duration=0.05, disturbances=quadctl.Disturbances())
    try:
        r = quadctl.batch.monte_carlo(s, 4, vary=vary, seed=seed, workers=1, chunk_size=3)
    except ParameterError as e:  # a distribution no run can draw from, refused before any flies
        assert not isinstance(e, quadctl.batch.InvalidDraw) and str(e).startswith("vary["), e
        return
    assert list(r.table["index"]) == [0, 1, 2, 3]
    for status in r.table["status"]:
        hypothesis.event(status)
    assert set(r.table["status"]) <= {"completed", "diverged", "faulted", "invalid"}
    for i in range(4):
        if r.table["status"][i] == "invalid":
            with pytest.raises(quadctl.batch.InvalidDraw):
                quadctl.batch.run_scenario(s, i, vary, seed)
