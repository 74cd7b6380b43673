"""The paper's control structure on real vehicles (issue "A controller that flies them"):
thrust vector with limits, allocation, anti-windup, bounded adaptation, origin-free inputs and
the gain rule, each checked on flights."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import quadctl

HELIX = "hummingbird-helix"
PAYLOAD = "crazyflie-payload"
UNSEEN = quadctl.Vehicle(
    "test-650",
    quadctl.QuadParams(m=1.6, d=0.32, ixx=0.03, iyy=0.032, izz=0.055, b=1.6e-5, kappa=3.1e-7, omega_max=750.0),
    quadctl.Actuators(omega_min=60.0, omega_max=750.0, motor_tau=0.035, layout="x"),
)
"""A 1.6 kg vehicle with an idle speed that no preset resembles, built as a user would."""


def fly(scenario: quadctl.Scenario, controller: str, rule: bool = True, **kw) -> quadctl.SimResult:
    gains = scenario.vehicle.gains(controller, scenario.rate_hz) if rule else scenario.gains
    return quadctl.simulate(scenario.replace(gains=gains), controller=controller, **kw)


def rms_after_5s(r: quadctl.SimResult) -> float:
    return r.metrics["pos_rms_after_transient_total"]


def on(vehicle: str | quadctl.Vehicle, scenario: str, payload: float = 0.0) -> quadctl.Scenario:
    v = quadctl.vehicle(vehicle)
    return quadctl.scenario(scenario).replace(vehicle=v, payload=payload * v.params.m)


@pytest.mark.parametrize("vehicle", ["crazyflie", "hummingbird", "px4-sih", "x500", UNSEEN])
def test_the_proposed_controller_with_the_rule_beats_se3_on_every_vehicle(vehicle):
    nominal, heavy = on(vehicle, HELIX), on(vehicle, HELIX, payload=0.3)
    ours, se3 = fly(nominal, "rbfnn-intsmc"), fly(nominal, "se3", rule=False)
    assert ours.completed and se3.completed
    assert rms_after_5s(ours) <= rms_after_5s(se3)
    ours, se3 = fly(heavy, "rbfnn-intsmc"), fly(heavy, "se3", rule=False)
    assert ours.completed and rms_after_5s(ours) <= 0.25 * rms_after_5s(se3)
    a = heavy.actuators
    assert np.all((ours.rotor_speeds >= a.omega_min) & (ours.rotor_speeds <= a.omega_max))


@pytest.mark.parametrize(("tau", "bound"), [(0.1, 0.004), (0.15, 0.012), (0.3, 0.08)])
def test_se3_flies_motors_too_slow_for_rotorpys_gains(tau, bound):
    """Above kw / kR = 86 ms of motor lag (with the control period) RotorPy's attitude gains
    lose the loop (Routh on tau s^3 + s^2 + kw s + kR); the rule slows SE3 for such motors
    (``gain_rule::se3_gains``) and it flies, behind the proposed controller as on the
    presets."""
    slow = quadctl.Vehicle("test-slow", UNSEEN.params, dataclasses.replace(UNSEEN.actuators, motor_tau=tau))
    s = quadctl.scenario(HELIX).replace(vehicle=slow)
    assert quadctl.simulate(s.replace(gains=quadctl.Gains()), "se3", record="metrics").status == "diverged"
    se3, ours = fly(s, "se3", record="metrics"), fly(s, "rbfnn-intsmc", record="metrics")
    assert se3.completed and ours.completed
    assert rms_after_5s(ours) < rms_after_5s(se3) < bound
    g = slow.gains("se3", s.rate_hz)
    assert g.se3_kw / ((tau + 1 / s.rate_hz) * g.se3_kr) == pytest.approx(1 / 0.85, rel=1e-12)


@pytest.mark.parametrize("scenario", ["crazyflie-helix", "crazyflie-payload", "hummingbird-helix", "hummingbird-wind"])
@pytest.mark.parametrize("controller", ["rbfnn-intsmc", "pd-intsmc", "bs-nlhinf", "intbs-nlhinf"])
def test_every_controller_with_the_rule_completes_every_rotor_scenario(scenario, controller):
    r = fly(quadctl.scenario(scenario), controller)
    assert r.completed, r.message
    a = r.scenario.actuators
    assert np.all((r.rotor_commands >= a.omega_min) & (r.rotor_commands <= a.omega_max))


def test_the_hour_of_noise_keeps_the_weights_bounded_and_the_error_steady():
    s = quadctl.scenario("hummingbird-noise-1h")
    r = fly(s, "rbfnn-intsmc", record=50)
    assert r.completed
    assert r.diagnostics["w_norm"].max() <= r.scenario.gains.w_max
    e = np.linalg.norm(r.position_error, axis=1)
    first, last = (np.sqrt(np.mean(e[w] ** 2)) for w in (r.t < 600.0, r.t >= 3000.0))
    assert last <= 1.02 * first, (first, last)


def test_a_helix_10_m_from_the_origin_flies_as_at_the_origin():
    s = quadctl.scenario("crazyflie-helix")
    t = s.trajectory
    far = dataclasses.replace(
        t,
        x=dataclasses.replace(t.x, offset=t.x.offset + 10.0),
        y=dataclasses.replace(t.y, offset=t.y.offset - 6.0),
        z=dataclasses.replace(t.z, offset=t.z.offset + 4.0),
    )
    moved = (s.initial_state[0] + 10.0, s.initial_state[1] - 6.0, s.initial_state[2] + 4.0) + s.initial_state[3:]
    here, there = fly(s, "rbfnn-intsmc"), fly(s.replace(trajectory=far, initial_state=moved), "rbfnn-intsmc")
    assert rms_after_5s(there) == pytest.approx(rms_after_5s(here), rel=0.10)
    # The paper's inputs hold the absolute reference: far from the origin the network stops helping.
    paper_inputs = dataclasses.replace(s.vehicle.gains("rbfnn-intsmc", s.rate_hz), network_inputs="paper")
    near = quadctl.simulate(s.replace(gains=paper_inputs), "rbfnn-intsmc")
    away = quadctl.simulate(s.replace(trajectory=far, initial_state=moved, gains=paper_inputs), "rbfnn-intsmc")
    assert rms_after_5s(away) > 1.5 * rms_after_5s(near)


def test_the_bounded_adaptive_law_is_the_same_at_250_hz_and_2_khz():
    s = quadctl.scenario("crazyflie-payload").replace(duration=10.0)
    g = s.vehicle.gains("rbfnn-intsmc", 250.0)
    slow = quadctl.simulate(s.replace(rate_hz=250.0, gains=g), "rbfnn-intsmc")
    fast = quadctl.simulate(s.replace(rate_hz=2000.0, gains=g), "rbfnn-intsmc")
    assert slow.completed and fast.completed
    w_slow = np.interp(fast.t, slow.t, slow.diagnostics["w_norm"])
    assert np.max(np.abs(w_slow - fast.diagnostics["w_norm"])) < 0.05 * fast.diagnostics["w_norm"].max()
    assert rms_after_5s(slow) == pytest.approx(rms_after_5s(fast), rel=0.1)


@pytest.mark.parametrize("scenario", ["paper-4.1", "paper-4.3"])
@pytest.mark.parametrize("controller", ["rbfnn-intsmc", "pd-intsmc"])
def test_the_paper_mode_flies_without_the_uncertainty(scenario, controller):
    r = quadctl.simulate(quadctl.scenario(scenario).replace(uncertainty=False), controller=controller)
    assert r.completed, r.message
    assert r.metrics["pos_rms_after_transient_total"] < 0.3


def test_paper_4_1_without_uncertainty_floors_the_thrust_and_keeps_the_attitude_bounded():
    r = quadctl.simulate(quadctl.scenario("paper-4.1").replace(uncertainty=False))
    flags = r.diagnostics["flags"]
    floored = (flags & quadctl.model.labels.FLAG_THRUST_FLOOR) > 0
    assert floored.any()
    # While floored the command points the floor's thrust along a: never an arcsin clamp there.
    clamps = (flags & (quadctl.model.labels.FLAG_PHI_CLAMP | quadctl.model.labels.FLAG_THETA_CLAMP)) > 0
    assert not (floored & clamps).any()
    assert np.all(np.abs(r.diagnostics["attitude_command"]) <= math.pi / 2)


def test_the_controller_returns_what_the_rotors_can_make_and_the_rotor_commands():
    v = quadctl.vehicle("crazyflie")
    c = quadctl.Controller("rbfnn-intsmc", vehicle=v)
    assert c.gains == v.gains("rbfnn-intsmc", 500.0) and c.gains.tilt_max > 0
    state = np.zeros(12)
    state[2] = 1.0
    far_away = quadctl.setpoint(
        quadctl.Harmonic(omega=0.0, x=quadctl.Axis(offset=5.0), z=quadctl.Axis(offset=1.0)), 0.0
    )
    u = c.update(0.0, state, far_away)
    d = c.diagnostics()
    omega = d["rotor_commands"]
    a = v.actuators
    assert np.all((omega >= a.omega_min) & (omega <= a.omega_max))
    # The returned [T, tau] is what these rotor speeds make (eq. 1 for the X layout, tau = W^T M_b).
    w = omega**2
    assert u[0] == pytest.approx(v.params.b * w.sum(), rel=1e-12)
    assert d["flags"] & quadctl.model.labels.FLAG_TILT_LIMIT


def test_the_rule_refuses_a_vehicle_that_cannot_lift_itself():
    weak = quadctl.Vehicle(
        "weak", quadctl.QuadParams(m=1.0, b=1e-6, omega_max=1000.0), quadctl.Actuators(omega_max=1000.0)
    )
    with pytest.raises(quadctl.ParameterError, match="actuators.omega_max must be high enough for the rotors to lift"):
        weak.gains("rbfnn-intsmc")


def test_every_feature_is_off_at_the_paper_gains():
    g = quadctl.Gains()
    assert (g.tilt_max, g.adapt_sigma, g.adapt_emod, g.w_max, g.accel_ff, g.network_inputs) == (0, 0, 0, 0, 0, "paper")
    assert quadctl.vehicle("paper").gains("rbfnn-intsmc", 1000.0) == g
