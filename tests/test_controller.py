"""``quadctl.Controller``: the core's controller driven from a user's own loop."""

from __future__ import annotations

import numpy as np
import pytest

import quadctl

SHORT = quadctl.scenario("paper-4.1").replace(duration=1.0, disturbances=quadctl.Disturbances())


@pytest.mark.parametrize("name", quadctl.CONTROLLERS)
def test_controller_reproduces_the_closed_loop(name):
    """Fed the states of a recorded flight, the controller gives that flight's controls."""
    flight = quadctl.simulate(SHORT, controller=name)
    c = quadctl.Controller(name, params=SHORT.params, gains=SHORT.gains, rate_hz=SHORT.rate_hz)
    refs = quadctl.sample_reference(SHORT.trajectory, flight.t)
    out = np.array([c.update(t, s, r) for t, s, r in zip(flight.t, flight.state, refs, strict=True)])
    np.testing.assert_array_equal(out, flight.control)
    d = c.diagnostics()
    np.testing.assert_array_equal(d["eta_r"], flight.reference[-1, 3:6])


def test_reset_restarts_the_controller():
    c = quadctl.Controller("rbfnn-intsmc")
    s = np.array(SHORT.initial_state)
    r = quadctl.sample_reference(SHORT.trajectory, 0.0)
    first = c.update(0.0, s, r)
    for k in range(1, 50):
        c.update(k * 1e-3, s, r)
    assert c.diagnostics()["w_norm"] > 0
    c.reset()
    assert c.diagnostics()["w_norm"] == 0
    np.testing.assert_array_equal(c.update(0.0, s, r), first)


def test_accepts_lists_and_reports_its_settings():
    c = quadctl.Controller("pd-intsmc", rate_hz=500)
    u = c.update(0.0, [0.0] * 12, [0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    assert u.shape == (4,) and u[0] > 0
    assert (c.rate_hz, c.name) == (500.0, "pd-intsmc")
    assert "pd-intsmc" in repr(c)


def test_sample_reference_matches_the_reference_implementation():
    from quadctl.reference import sample_trajectory

    for name in ("paper-4.1", "paper-4.2", "paper-4.3"):
        tr = quadctl.scenario(name).trajectory
        t = np.linspace(0.0, 50.0, 301)
        rust = quadctl.sample_reference(tr, t)
        ref = np.array([sample_trajectory(tr, ti) for ti in t])
        assert rust.shape == (301, 12)
        np.testing.assert_allclose(rust, ref, rtol=0, atol=1e-13)
