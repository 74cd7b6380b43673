"""The paper's claims, as numbers (section 4). Thresholds are set from measured values with a
margin of about 2x, so that a regression in the controllers fails while rounding does not.
Measured figures (Rust backend, `quadctl reproduce`) are quoted beside each threshold."""

from __future__ import annotations

import numpy as np
import pytest

import quadctl


def _recoveries(result):
    return {r["channel"]: r["recovery_time"] for r in result.metrics["recovery"]}


# --- Example 4.1: circle, sustained steps on all six DOF, uncertainty Delta -------------------


def test_4_1_proposed_controller_converges_and_rejects_the_steps(fly):
    r = fly("paper-4.1", "rbfnn-intsmc")
    m = r.metrics
    assert r.completed
    # After the initial transient (t >= 5 s) the position error stays below 10 cm (measured 5.2 cm,
    # right after the 5 N step on z at 25 s).
    assert m["pos_max_after_transient_total"] < 0.10
    # Null steady-state error under all six sustained steps: 1.4 mm RMS over the last 5 s.
    assert m["steady_state_pos_total"] < 0.005
    # Every step is recovered into the 5 cm band within a second (measured <= 0.37 s).
    rec = _recoveries(r)
    assert set(rec) == {"x", "y", "z", "phi", "theta", "psi"}
    assert all(v is not None and v <= 1.0 for v in rec.values()), rec
    # The weights stay bounded (max norm 17.6) and settle.
    w = r.diagnostics["w_norm"]
    assert np.isfinite(w).all() and w.max() < 50.0


def test_4_1_pd_intsmc_keeps_a_persistent_offset(fly):
    """The paper: without the RBFNN compensation the vehicle leaves the trajectory when a
    disturbance arrives and never reaches it again."""
    pd = fly("paper-4.1", "pd-intsmc").metrics
    nn = fly("paper-4.1", "rbfnn-intsmc").metrics
    # Measured 0.27 m against 1.4 mm: the offset is ~190 times larger; require 10x.
    assert pd["steady_state_pos_total"] > 0.1
    assert pd["steady_state_pos_total"] > 10 * nn["steady_state_pos_total"]
    assert all(v is None for v in _recoveries(fly("paper-4.1", "pd-intsmc")).values())


@pytest.mark.parametrize("controller", ["rbfnn-intsmc", "pd-intsmc"])
def test_4_1_attitude_errors_return_to_zero(fly, controller):
    """The integral sliding mode attitude loop gives null steady-state attitude error under the
    5 N m torque steps (measured 1.1e-5 rad RMS over the last 5 s)."""
    m = fly("paper-4.1", controller).metrics
    assert m["steady_state_att_total"] < 1e-3
    assert m["att_max_after_transient_total"] < 0.06  # measured 0.027 rad, at the torque onsets


# --- Example 4.2: line stretches with Gaussian noise on all six DOF ---------------------------


def test_4_2_errors_stay_bounded_under_noise(fly):
    r = fly("paper-4.2", "rbfnn-intsmc")
    assert r.completed and r.t_end == quadctl.scenario("paper-4.2").duration
    m = r.metrics
    assert m["pos_max_after_transient_total"] < 0.06  # measured 2.7 cm
    assert m["att_max_after_transient_total"] < 0.06  # measured 0.027 rad
    noise = r.diagnostics["noise"][:-1]
    assert noise.std(axis=0) == pytest.approx(np.ones(6), abs=0.03)
    assert np.abs(noise.mean(axis=0)).max() < 0.03


def test_4_2_same_seed_same_flight_different_seed_different_noise(fly):
    base = fly("paper-4.2", "rbfnn-intsmc")
    again = quadctl.simulate(quadctl.scenario("paper-4.2"))
    assert base.state.tobytes() == again.state.tobytes()
    assert base.diagnostics["noise"].tobytes() == again.diagnostics["noise"].tobytes()
    s = quadctl.scenario("paper-4.2")
    other = quadctl.simulate(s.replace(noise=quadctl.Noise(sd=s.noise.sd, seed=s.noise.seed + 1)))
    assert not np.array_equal(other.diagnostics["noise"], base.diagnostics["noise"])
    assert not np.array_equal(other.state, base.state)
    # Another draw of the same noise: a comparable flight.
    assert other.metrics["pos_max_after_transient_total"] < 0.10


# --- Example 4.3: vertical helix against backstepping / nonlinear H-infinity -------------------


def test_4_3_bs_nlhinf_has_a_steady_state_error_the_proposed_controller_does_not(fly):
    bs = fly("paper-4.3", "bs-nlhinf").metrics
    nn = fly("paper-4.3", "rbfnn-intsmc").metrics
    assert bs["steady_state_pos_total"] > 0.1  # measured 0.35 m
    assert nn["steady_state_pos_total"] < 0.03  # measured 0.011 m
    assert bs["steady_state_att_total"] > 0.05  # measured 0.108 rad: no integral action
    assert nn["steady_state_att_total"] < 1e-3


def test_4_3_integral_backstepping_removes_most_of_it(fly):
    bs = fly("paper-4.3", "bs-nlhinf").metrics
    intbs = fly("paper-4.3", "intbs-nlhinf").metrics
    # Measured 0.0128 m against 0.347 m (4 %); require under a quarter.
    assert intbs["steady_state_pos_total"] < 0.25 * bs["steady_state_pos_total"]
    assert intbs["steady_state_att_total"] < 1e-3


def test_4_3_proposed_controller_recovers_faster_than_intbs(fly):
    """The paper: compared with IntBS/NLH-infinity, the proposed controller reduces the
    convergence time under the same disturbances (measured: 0 s for x, y, z - the proposed
    controller never leaves the 5 cm band - against 0.91, 0.80 and 0.97 s)."""
    nn = _recoveries(fly("paper-4.3", "rbfnn-intsmc"))
    intbs = _recoveries(fly("paper-4.3", "intbs-nlhinf"))
    for ch in ("x", "y", "z"):
        assert nn[ch] is not None and intbs[ch] is not None
        assert nn[ch] < 0.5 * intbs[ch] or nn[ch] == 0.0


def test_4_1_no_attitude_limit_cycle(fly):
    """The command filter's lag must not destabilise the adaptive loop's mode (~24 rad/s):
    between 1 and 5 s the commanded roll only follows the trajectory (measured peak-to-peak
    0.083 rad; with filter_wn = 50 it oscillates by 1.03 rad, docs/controllers.md)."""
    r = fly("paper-4.1", "rbfnn-intsmc")
    window = (r.t > 1.0) & (r.t < 5.0)
    assert np.ptp(r.reference[window, 3]) < 0.2
    assert np.ptp(r.reference[window, 4]) < 0.4  # measured 0.229
    assert not r.diagnostics["flags"].any()
