"""A scenario's gains: the gain rule by default (``GainRule``), or gains it names (``Gains``);
``Scenario.gains_for`` resolves them for a controller, in Python, in scenario files, in sweeps
and in the environments."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import pytest

import quadctl
from quadctl import GainRule, Gains, ParameterError, ScenarioError, batch
from quadctl.io import parse_scenario, scenario_to_toml
from quadctl.model.config import flight_config, gains_config

HELIX = quadctl.scenario("crazyflie-helix")
PAPER = quadctl.scenario("paper-4.1")
SE3_GAINS = ("se3_kp_xy", "se3_kp_z", "se3_kd_xy", "se3_kd_z", "se3_kr", "se3_kw")


def test_a_scenario_naming_no_gains_flies_the_rule_for_each_controller():
    bare = quadctl.Scenario(name="bare", trajectory=quadctl.Harmonic(omega=0.0), initial_state=(0.0,) * 12, duration=1)
    assert bare.gains == GainRule()
    for c in quadctl.CONTROLLERS:
        assert bare.gains_for(c) == Gains()  # the paper's vehicle: the paper's gains
        assert HELIX.gains_for(c) == HELIX.vehicle.gains(c, HELIX.rate_hz)
    # The rule's gains differ between the controllers (SE3 keeps its own, RotorPy's, here 1.5 %
    # slower for the Crazyflie's 72 ms motors and the 2 ms period) ...
    se3 = HELIX.gains_for("se3")
    assert HELIX.gains_for("rbfnn-intsmc") != se3 != Gains()
    assert dataclasses.replace(se3, **{f: getattr(Gains(), f) for f in SE3_GAINS}) == Gains()
    assert se3.se3_kw / Gains().se3_kw == pytest.approx(0.985, abs=1e-3)
    assert HELIX.gains_for("rbfnn-intsmc").se3_kr == se3.se3_kr  # for an onboard attitude loop
    # ... and follow the scenario's vehicle and rate, as they are when it flies.
    slow = HELIX.replace(rate_hz=250.0)
    assert slow.gains_for("pd-intsmc") == HELIX.vehicle.gains("pd-intsmc", 250.0) != HELIX.gains_for("pd-intsmc")
    moved = HELIX.replace(vehicle="hummingbird")
    assert moved.gains == GainRule() and moved.gains_for("bs-nlhinf") == quadctl.vehicle("hummingbird").gains(
        "bs-nlhinf", 500.0
    )
    # Named gains stay named, whatever the vehicle.
    assert PAPER.replace(vehicle="crazyflie").gains_for("rbfnn-intsmc") == Gains()


def test_replace_names_the_gains_or_changes_the_rules():
    assert HELIX.replace(gains="paper").gains == Gains()
    assert PAPER.replace(gains="rule").gains == GainRule()
    changed = HELIX.replace(gains={"kv": 10}).replace(gains={"lam": 2.0, "kv": 12.0})
    assert changed.gains == GainRule({"lam": 2.0, "kv": 12.0})
    g = changed.gains_for("rbfnn-intsmc")
    rule = HELIX.gains_for("rbfnn-intsmc")
    assert (g.lam, g.kv) == (2.0, 12.0) and dataclasses.replace(g, lam=rule.lam, kv=rule.kv) == rule
    # On named gains a dict changes those gains, as before.
    assert PAPER.replace(gains={"kv": 10.0}).gains == Gains(kv=10.0)


def test_a_rule_is_checked_and_normalised_like_gains():
    assert GainRule({"kv": 10, "lam": 2}) == GainRule((("lam", 2.0), ("kv", 10.0)))
    assert GainRule({"kv": 10}).changes == (("kv", 10.0),)
    assert hash(GainRule({"kv": 10})) == hash(GainRule({"kv": 10.0}))
    assert repr(GainRule({"kv": 10})) == "GainRule({'kv': 10.0})" and repr(GainRule()) == "GainRule()"
    with pytest.raises(ParameterError, match="Gains has no field 'kp'") as e:
        HELIX.replace(gains={"kp": 1.0})
    assert e.value.field == "Gains.kp"
    with pytest.raises(ParameterError, match=r"Gains\.kv .*-1") as e:
        GainRule({"kv": -1.0})
    assert e.value.field == "Gains.kv"
    with pytest.raises(ParameterError, match="tilt_max"):
        HELIX.replace(gains={"tilt_max": 2.0})
    with pytest.raises(ParameterError, match="'paper', 'rule'") as e:
        HELIX.replace(gains="papers")
    assert e.value.field == "Scenario.gains"
    with pytest.raises(ParameterError, match="Scenario.gains must be"):
        HELIX.replace(gains=3.0)
    with pytest.raises(AttributeError, match=r"gains_for\(controller\)\.kv"):
        HELIX.gains.kv  # noqa: B018


def test_a_vehicle_the_rule_refuses_is_refused_with_the_rule_and_flies_with_named_gains():
    heavy = dataclasses.replace(HELIX.params, m=0.2)  # 4 b omega_max^2 is about 0.8 m g
    with pytest.raises(ParameterError, match="gain rule has no gains") as e:
        HELIX.replace(params=heavy)
    assert e.value.field == "Scenario.actuators.omega_max"
    r = quadctl.simulate(HELIX.replace(params=heavy, gains="paper", duration=0.2), record="metrics")
    assert r.status == "diverged"  # it cannot climb, but it flies
    text = scenario_to_toml(HELIX).replace("[vehicle.params]\nm = 0.03", "[vehicle.params]\nm = 0.2")
    with pytest.raises(ScenarioError, match=r"vehicle\.actuators\.omega_max = 2500"):
        parse_scenario(text, "heavy.toml")


def test_gains_tables_in_files():
    base = scenario_to_toml(HELIX).split("[gains]")[0]
    assert parse_scenario(base).gains == GainRule()  # no [gains]: the rule
    assert parse_scenario(base + "[gains]\nkv = 12\n").gains == Gains(kv=12.0)  # no preset: the paper's, changed
    assert parse_scenario(base + "[gains]\n").gains == Gains()
    assert parse_scenario(base + '[gains]\npreset = "paper"\nlam = 2\n').gains == Gains(lam=2.0)
    assert parse_scenario(base + '[gains]\npreset = "rule"\nkv = 12\n').gains == GainRule({"kv": 12.0})
    with pytest.raises(ScenarioError, match=r'f.toml: gains.preset = "papers" is not a gains preset'):
        parse_scenario(base + '[gains]\npreset = "papers"\n', "f.toml")
    with pytest.raises(ScenarioError, match=r"f.toml: gains.preset = 1 must be a string"):
        parse_scenario(base + "[gains]\npreset = 1\n", "f.toml")
    with pytest.raises(ScenarioError, match=r"f.toml: gains.kv = -1 is invalid: Gains.kv "):
        parse_scenario(base + '[gains]\npreset = "rule"\nkv = -1\n', "f.toml")
    with pytest.raises(ScenarioError, match="unknown key gains.kp"):
        parse_scenario(base + '[gains]\npreset = "rule"\nkp = 1\n', "f.toml")


@pytest.mark.parametrize(
    "gains",
    [GainRule(), GainRule({"kv": 10.0, "centers": (-3, -2, -1, 0, 1, 2, 3)}), Gains(), Gains(kv=12.0), "paper"],
)
@pytest.mark.parametrize("base", [HELIX, PAPER])
def test_scenario_to_toml_round_trips_every_kind_of_gains(base, gains):
    s = base.replace(gains=gains)
    text = scenario_to_toml(s)
    assert text.count("[gains]") == 1 and ('preset = "rule"' in text) == isinstance(s.gains, GainRule)
    assert parse_scenario(text) == s


def test_sweeps_vary_the_rules_gains_and_hash_what_flies(tmp_path):
    s = HELIX.replace(duration=2.0)
    run = batch.run_scenario(s, 3, vary={"gains.kv": ("uniform", 5.0, 10.0)})
    assert isinstance(run.gains, GainRule) and 5.0 <= run.gains_for("rbfnn-intsmc").kv <= 10.0
    with pytest.raises(ParameterError, match="Gains has no field 'kp'"):
        batch.monte_carlo(s, 2, vary={"gains.kp": 1.0})
    # A draw the rule refuses (a vehicle too heavy to lift) fails its run only.
    r = batch.monte_carlo(s, 4, vary={"params.m": ("choice", [0.027, 0.2])}, seed=1)
    heavy = r.table["params.m"] == 0.2
    assert heavy.any() and (~heavy).any()
    assert set(r.table["status"][heavy]) == {"invalid"} and set(r.table["status"][~heavy]) == {"completed"}
    # The hash is of what the controller flies: the rule's gains, the same when named by hand.
    assert batch.scenario_hash(s) == batch.scenario_hash(s.replace(gains=s.gains_for("rbfnn-intsmc")))
    assert batch.scenario_hash(s) != batch.scenario_hash(s.replace(gains="paper"))
    se3 = s.replace(gains=s.gains_for("se3"))
    assert batch.scenario_hash(s, "se3") == batch.scenario_hash(se3) != batch.scenario_hash(s)
    # Named gains hash as they always did, so that sweeps begun before resume.
    doc = {"flight": flight_config(PAPER), "gains": gains_config(PAPER.gains)}
    assert batch.scenario_hash(PAPER) == hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    batch.monte_carlo(s, 2, controller="se3", out_dir=tmp_path)
    manifest = json.loads((tmp_path / batch.MANIFEST).read_text())["settings"]
    assert manifest["scenario_sha256"] == batch.scenario_hash(s, "se3")


def test_the_reference_backend_flies_the_same_default():
    s = HELIX.replace(duration=0.5)
    ours = quadctl.simulate(s, "rbfnn-intsmc")
    oracle = quadctl.simulate(s, "rbfnn-intsmc", backend="reference")
    assert ours.completed and oracle.completed
    assert abs(oracle.state - ours.state).max() < 1e-12


def test_the_attitude_environment_flies_the_scenarios_gains():
    pytest.importorskip("gymnasium")
    from quadctl.gym import make_config

    track = make_config("track", action="attitude")  # crazyflie-helix: the rule
    assert track.scenario.gains == HELIX.gains_for("rbfnn-intsmc")
    named = HELIX.replace(gains={"k_n": 30.0})
    assert make_config("track", scenario=named, action="attitude").scenario.gains.k_n == 30.0
    # Gains named for one vehicle are not flown on another the environment puts in its place.
    moved = make_config("track", scenario=PAPER, vehicle="hummingbird", action="attitude")
    assert moved.scenario.gains == quadctl.vehicle("hummingbird").gains("rbfnn-intsmc", PAPER.rate_hz)
    changed = make_config("hover", action="attitude", attitude_gains={"k_n": 25.0})
    assert changed.scenario.gains.k_n == 25.0
