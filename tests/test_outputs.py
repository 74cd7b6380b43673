"""Outputs and loop rates (docs/controllers.md): the position law at its own rate, the
``thrust-attitude`` and ``thrust-rates`` outputs, and the SE3 onboard attitude loop they feed;
the Rust core against the pure-Python reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import quadctl
from quadctl.reference.controllers import make_controller
from quadctl.reference.dynamics import body_rate_matrix
from quadctl.reference.onboard import Onboard, Se3AttitudeLoop

CF = quadctl.scenario("crazyflie-helix")
HB = quadctl.scenario("hummingbird-helix")
RATES = ("rbfnn-intsmc", "pd-intsmc", "se3")  # the controllers whose attitude law has a rate loop


def rms_after_5s(r: quadctl.SimResult) -> float:
    w = r.t >= 5.0
    e = np.linalg.norm(r.state[w, :3] - r.reference[w, :3], axis=1)
    return float(np.sqrt(np.mean(e**2)))


def controller(s: quadctl.Scenario, name: str, **options: object) -> quadctl.Controller:
    return quadctl.Controller(name, vehicle=s.vehicle, rate_hz=s.rate_hz, **options)


@pytest.mark.parametrize("name", ["rbfnn-intsmc", "pd-intsmc"])
def test_split_loops_fly_the_crazyflie_helix_within_twice_the_single_rate_error(name):
    """Position law at 100 Hz, attitude law at 500 Hz, the gain rule's gains."""
    single = rms_after_5s(quadctl.simulate(CF, name))
    r = quadctl.simulate(CF, controller=controller(CF, name, outer_rate_hz=100.0))
    split = rms_after_5s(r)
    print(f"{name}: RMS after 5 s, single rate 500 Hz {single:.3e} m, split 100/500 Hz {split:.3e} m")
    assert r.status == "completed"
    # Measured: rbfnn-intsmc 0.228 mm single, 0.238 mm split; pd-intsmc 0.570, 0.595 mm.
    assert split < 2.0 * single
    assert split > single  # the position law does see its slower rate


def test_the_split_position_law_runs_every_fifth_period_and_holds_its_command():
    c = controller(CF, "rbfnn-intsmc", outer_rate_hz=100.0)
    flight = quadctl.simulate(CF.replace(duration=0.5), "rbfnn-intsmc")
    commands, f_hats = [], []
    for t, s, sp in zip(flight.t, flight.state, flight.setpoints, strict=True):
        c.update(t, s, sp)
        d = c.diagnostics()
        commands.append(d["attitude_command"].copy())
        f_hats.append(d["f_hat"].copy())
    commands = np.array(commands)
    changed = np.any(commands[1:] != commands[:-1], axis=1)
    k = np.arange(1, len(commands))
    assert not changed[k % 5 != 0].any()
    assert changed[k % 5 == 0].mean() > 0.9
    f_hats = np.array(f_hats)
    assert not np.any(f_hats[1:] != f_hats[:-1], axis=1)[k % 5 != 0].any()


@pytest.mark.parametrize("scenario", [CF, HB], ids=lambda s: s.name)
@pytest.mark.parametrize("output", ["thrust-attitude", "thrust-rates"])
@pytest.mark.parametrize("name", quadctl.CONTROLLERS)
def test_attitude_and_rate_outputs_fly_through_the_se3_onboard_loop(scenario, output, name):
    if output == "thrust-rates" and name in ("bs-nlhinf", "intbs-nlhinf"):
        pytest.skip("refused: see test_unsupported_combinations_are_refused_by_name")
    r = quadctl.simulate(scenario, controller=controller(scenario, name, output=output, attitude_loop="se3"))
    rms = rms_after_5s(r)
    direct = rms_after_5s(quadctl.simulate(scenario, name))
    print(f"{scenario.name} {name} {output} + se3 loop: RMS after 5 s {rms:.3e} m (thrust-torques {direct:.3e} m)")
    assert r.status == "completed" and r.t_end == scenario.duration
    if output == "thrust-rates" and name != "se3":
        # The IntSMC outer loop with SE3's rate loop inside: within 5 % of the whole cascade.
        assert rms < 1.05 * direct
    else:
        # Measured 0.3 - 2.7 mm (the Hummingbird's adaptive law through the attitude setpoint,
        # with its adaptation placed against the SE3 loop: 2.65 mm).
        assert rms < 3e-3


def test_through_an_attitude_setpoint_the_adaptation_follows_the_onboard_loop():
    """The SE3 loop tracks an attitude setpoint without its rate, a lag of kw / kR = 86 ms
    (11.7 rad/s); the Hummingbird's attitude bandwidth under the rule is 15.05 rad/s. With the
    adaptive mode at w_a / 5 the adaptive law and that lag make a 1 rad roll oscillation (0.108
    m RMS); the rule places it at 11.7 / 5 rad/s instead (gain_rule::vehicle_gains_flown)."""
    options = {"output": "thrust-attitude", "attitude_loop": "se3"}
    rule = HB.vehicle.gains("rbfnn-intsmc", HB.rate_hz, **options)
    plain = HB.vehicle.gains("rbfnn-intsmc", HB.rate_hz)
    assert rule.adapt == pytest.approx(plain.adapt * (rule.se3_kr / rule.se3_kw / plain.k_w) ** 2, rel=1e-12)
    assert dataclasses.replace(rule, adapt=plain.adapt, adapt_emod=plain.adapt_emod) == plain
    flown = quadctl.simulate(HB, controller=controller(HB, "rbfnn-intsmc", **options))
    before = quadctl.simulate(HB, controller=controller(HB, "rbfnn-intsmc", gains=plain, **options))
    roll = (before.t >= 10) & (before.t < 11)
    assert np.ptp(before.state[roll, 3]) > 0.8 and 0.05 < rms_after_5s(before) < 0.2
    assert np.ptp(flown.state[roll, 3]) < 0.05 and rms_after_5s(flown) < 3e-3
    # A scenario with those options flies the same gains, and so does its sweep.
    s = HB.replace(controller_options=quadctl.ControllerOptions(**options))
    assert s.gains_for("rbfnn-intsmc") == rule and s.gains_for("pd-intsmc") == HB.gains_for("pd-intsmc")


def test_se3_through_its_own_rate_loop_is_se3():
    whole = quadctl.simulate(CF, "se3")
    rates = quadctl.simulate(CF, controller=controller(CF, "se3", output="thrust-rates", attitude_loop="se3"))
    np.testing.assert_allclose(rates.state, whole.state, rtol=0, atol=1e-9)


def test_the_attitude_setpoint_is_the_controllers_own_eta_r():
    flight = quadctl.simulate(CF.replace(duration=1.0), "rbfnn-intsmc")
    for name in quadctl.CONTROLLERS:
        c = controller(CF, name, output="thrust-attitude")
        torques = controller(CF, name)
        for t, s, sp in list(zip(flight.t, flight.state, flight.setpoints, strict=True))[::7]:
            u = c.update(t, s, sp)
            torques.update(t, s, sp)
            np.testing.assert_array_equal(u[1:], c.diagnostics()["eta_r"])
            np.testing.assert_array_equal(c.diagnostics()["eta_r"], torques.diagnostics()["eta_r"])


def test_the_body_rates_are_w_of_eta_times_the_euler_rate_reference():
    """``[p_r, q_r, r_r] = W(eta) v`` with ``v`` of eq. (31), from the reference's outer loop."""
    flight = quadctl.simulate(CF.replace(duration=1.0), "rbfnn-intsmc")
    for name in ("rbfnn-intsmc", "pd-intsmc"):
        c = controller(CF, name, output="thrust-rates")
        ref = make_controller(name, c.params, c.gains, c.rate_hz, None, "thrust-torques")
        for t, s, sp in zip(flight.t, flight.state, flight.setpoints, strict=True):
            u = c.update(t, s, sp)
            d = c.diagnostics()
            v = ref.rate_reference(list(s), list(d["eta_r"]), list(d["eta_r_d"]))
            np.testing.assert_allclose(u[1:], body_rate_matrix(s[3:6]) @ np.array(v), rtol=1e-12, atol=1e-12)


def test_unsupported_combinations_are_refused_by_name():
    for name in ("bs-nlhinf", "intbs-nlhinf"):
        with pytest.raises(quadctl.ParameterError, match="single loop") as info:
            quadctl.Controller(name, output="thrust-rates")
        assert info.value.field == "output"
    refusals = [
        ({"output": "torques"}, "output", "output must be one of thrust-torques, thrust-attitude, thrust-rates"),
        ({"outer_rate_hz": 300.0}, "outer_rate_hz", "whole number"),
        ({"outer_rate_hz": 2000.0}, "outer_rate_hz", "at most the control rate"),
        ({"outer_rate_hz": 0.0}, "outer_rate_hz", "finite and > 0"),
        ({"outer_rate_hz": 5.0}, "gains.kv", "outer_rate_hz"),
        ({"attitude_loop": "se3"}, "attitude_loop", "thrust-attitude or thrust-rates"),
        ({"attitude_loop": "px4", "output": "thrust-rates"}, "attitude_loop", "must be one of se3"),
    ]
    for options, field, words in refusals:
        with pytest.raises(quadctl.ParameterError, match=words) as info:
            quadctl.Controller("rbfnn-intsmc", **options)
        assert info.value.field == field, options


def test_the_defaults_are_the_controller_as_before():
    flight = quadctl.simulate(CF.replace(duration=2.0), "rbfnn-intsmc")
    for name in quadctl.CONTROLLERS:
        plain = quadctl.simulate(CF.replace(duration=2.0), name)
        c = controller(CF, name, output="thrust-torques", outer_rate_hz=CF.rate_hz)
        assert (c.output, c.outer_rate_hz, c.attitude_loop) == ("thrust-torques", 500.0, None)
        out = np.array([c.update(t, s, sp) for t, s, sp in zip(plain.t, plain.state, plain.setpoints, strict=True)])
        np.testing.assert_array_equal(out, plain.control)
    assert flight.status == "completed"


# --- Agreement with the pure-Python reference -------------------------------------------------

CASES = [
    (name, output, outer)
    for name in quadctl.CONTROLLERS
    for output in ("thrust-torques", "thrust-attitude", "thrust-rates")
    for outer in (None, 100.0)
    if not (output == "thrust-rates" and name in ("bs-nlhinf", "intbs-nlhinf"))
]


@pytest.mark.parametrize(("name", "output", "outer"), CASES)
def test_rust_and_the_reference_agree(name, output, outer):
    """Along a flight of the mode itself (1.5 s of the Crazyflie helix), every output within 1e-8."""
    s = CF.replace(duration=1.5)
    rust = controller(s, name, output=output, outer_rate_hz=outer)
    act = s.actuators
    ref = make_controller(name, rust.params, rust.gains, s.rate_hz, act, output, outer)
    if output != "thrust-torques":
        flown = controller(s, name, output=output, outer_rate_hz=outer, attitude_loop="se3")
        ref_flown = Onboard(
            make_controller(name, rust.params, rust.gains, s.rate_hz, act, output, outer),
            Se3AttitudeLoop(rust.params, rust.gains, output, act),
        )
    else:
        flown, ref_flown = None, None
    flight = quadctl.simulate(s, controller=flown or controller(s, name, output=output, outer_rate_hz=outer))
    assert flight.status == "completed"
    if flown is not None:
        flown.reset()
    for t, x, sp in zip(flight.t, flight.state, flight.setpoints, strict=True):
        u = rust.update(t, x, sp)
        np.testing.assert_allclose(u, ref.update(t, x, sp), rtol=0, atol=1e-8)
        np.testing.assert_allclose(rust.diagnostics()["eta_r"], ref.eta_r, rtol=0, atol=1e-8)
        if flown is not None:
            np.testing.assert_allclose(flown.update(t, x, sp), ref_flown.update(t, x, sp), rtol=0, atol=1e-8)
            np.testing.assert_allclose(flown.setpoint(), ref_flown.setpoint, rtol=0, atol=1e-8)
