"""The geometric SE(3) controller ``se3`` on the paper's plant: tracking, the stiffness its gains
design, one gain set for every vehicle size, and what it cannot do (docs/controllers.md).

Figures are measured with the Rust backend; thresholds leave a margin of about 2x on tracking
and a few percent on the numbers that the design predicts."""

from __future__ import annotations

import numpy as np
import pytest

import quadctl
from quadctl.reference import rotation_matrix
from quadctl.reference.se3 import attitude_error

G = quadctl.Gains()
HELIX = quadctl.scenario("paper-4.3").replace(disturbances=quadctl.Disturbances(), uncertainty=False)
"""Example 4.3's helix without the steps and without the uncertainty Delta."""

VEHICLES = {
    "paper": quadctl.QuadParams(),
    # Mass, inertia, arm and rotor coefficients of ../shared/spec/real-vehicles.md (RotorPy).
    "crazyflie": quadctl.QuadParams(
        m=0.03, ixx=1.43e-5, iyy=1.43e-5, izz=2.89e-5, d=0.043, b=2.3e-8, kappa=7.8e-10, omega_max=2500.0
    ),
    "hummingbird": quadctl.QuadParams(
        m=0.5, ixx=3.65e-3, iyy=3.68e-3, izz=7.03e-3, d=0.17, b=5.57e-6, kappa=1.36e-7, omega_max=1500.0
    ),
}


def _position_error(r: quadctl.SimResult, after: float = 5.0) -> np.ndarray:
    keep = r.t >= after
    return np.linalg.norm(r.state[keep, :3] - r.reference[keep, :3], axis=1)


def test_se3_tracks_the_undisturbed_helix():
    """Measured: 0.82 mm RMS and 0.82 mm at most after 5 s, a constant lag. It is the tilt rate
    that w_d = psi_r_d R_d^T e3 does not feed forward: the tilt (a_r / g = 0.0127 rad) turns at
    0.5 rad/s, lagging by (kw / kR) 0.5 * 0.0127 = 5.5e-4 rad, an acceleration error of
    5.4e-3 m/s^2 that the position loop holds at 5.4e-3 / |kp - w^2 + i kd w| = 0.82 mm."""
    r = quadctl.simulate(HELIX, "se3")
    assert r.completed and r.diagnostics["flags"].max() == 0
    e = _position_error(r)
    assert np.sqrt(np.mean(e**2)) < 2e-3
    assert e.max() < 2e-3
    w, a_r = 0.5, 0.5 * 0.5**2  # the helix's rate (rad/s) and horizontal acceleration (m/s^2)
    tilt_lag = (G.se3_kw / G.se3_kr) * w * (a_r / 9.81)
    predicted = 9.81 * tilt_lag / abs(G.se3_kp_xy - w**2 + 1j * w * G.se3_kd_xy)
    assert np.sqrt(np.mean(e**2)) == pytest.approx(predicted, rel=0.01)  # 0.8170 vs 0.8166 mm
    # The attitude reference is R_d's Euler angles: yaw psi_r exactly, roll and pitch the tilt.
    np.testing.assert_allclose(r.reference[:, 5], np.pi / 3, atol=1e-14)
    assert np.abs(r.reference[r.t >= 5.0, 3:5]).max() == pytest.approx(0.0127, rel=0.02)


def test_one_gain_set_flies_every_vehicle_size_alike():
    """Position law per unit mass, attitude law per unit inertia with w x J w cancelled: the
    closed loop is the same for a 30 g and a 0.74 kg vehicle. What is left is the zero-order
    hold (w x J w changes within a period): at most 0.2 mm, during the initial yaw transient.
    The paper's controllers, with absolute torque gains, do not fly the 30 g vehicle at all."""
    base = quadctl.simulate(HELIX, "se3")
    rms = np.sqrt(np.mean(_position_error(base) ** 2))
    for name in ("crazyflie", "hummingbird"):
        p = VEHICLES[name]
        r = quadctl.simulate(HELIX.replace(params=p), "se3")
        assert r.completed
        assert np.abs(r.state - base.state).max() < 5e-4, name  # measured 8e-5, 1.8e-4
        assert np.sqrt(np.mean(_position_error(r) ** 2)) == pytest.approx(rms, rel=1e-9)
        # The thrust scales with the mass, nothing else.
        np.testing.assert_allclose(r.control[:, 0] / p.m, base.control[:, 0] / base.scenario.params.m, atol=1e-6)


@pytest.mark.parametrize(
    ("channel", "magnitude", "stiffness"),
    [
        (0, 5.0, 0.74 * G.se3_kp_xy),  # 5 N on x: offset 5 / (m kp_xy) = 1.04 m
        (2, 5.0, 0.74 * G.se3_kp_z),  # 5 N on z: 0.45 m
    ],
    ids=["x", "z"],
)
def test_a_constant_force_leaves_the_offset_the_position_gains_design(channel, magnitude, stiffness):
    """No integral action: a sustained force D is held at e = -D / (m kp). Measured within 0.02 %."""
    onset = [0.0] * 6
    mag = [0.0] * 6
    mag[channel], onset[channel] = magnitude, 5.0
    d = quadctl.Disturbances(magnitude=tuple(mag), onset=tuple(onset))
    r = quadctl.simulate(HELIX.replace(disturbances=d, duration=20.0), "se3")
    assert r.completed
    offset = r.state[-1, channel] - r.reference[-1, channel]
    assert offset == pytest.approx(-magnitude / stiffness, rel=1e-3)


@pytest.mark.parametrize("torque", [0.5, 1.0])
def test_a_constant_torque_leaves_the_attitude_error_the_attitude_gains_design(torque):
    """A sustained roll torque D is held at |e_R| = sin(angle) = D / (Ixx kR): 0.23 and 0.46 for
    0.5 and 1 N m on the paper's vehicle (measured within 0.2 %; the torque is the generalized
    one and the vehicle is slightly tilted)."""
    d = quadctl.Disturbances(magnitude=(0, 0, 0, torque, 0, 0), onset=(0, 0, 0, 5.0, 0, 0))
    r = quadctl.simulate(HELIX.replace(disturbances=d, duration=15.0), "se3")
    assert r.completed
    e_r = attitude_error(rotation_matrix(r.state[-1, 3:6]), rotation_matrix(r.reference[-1, 3:6]))
    expected = torque / (HELIX.params.ixx * G.se3_kr)
    assert -e_r[0] == pytest.approx(expected, rel=5e-3)
    assert np.abs(e_r[1:]).max() < 0.01 * expected


@pytest.mark.parametrize("name", ["paper-4.1", "paper-4.2", "paper-4.3"])
def test_se3_cannot_hold_the_papers_torque_steps(name):
    """A finding, not a defect of the implementation: the paper's 5 N m steps act on
    Ixx = 0.004 kg m^2, and with kR = 544 s^-2 they ask for |e_R| = 5 / (0.004 * 544) = 2.3,
    beyond the largest attitude error the law can express (|e_R| = sin(angle) <= 1). Every
    shipped flight leaves the envelope (roll > 1.5 rad) within 0.12 s of the step at 10 s."""
    r = quadctl.simulate(quadctl.scenario(name), "se3")
    assert r.status == "diverged"
    assert 10.0 < r.t_end < 10.12
    assert "phi" in r.message
    assert 5.0 / (HELIX.params.ixx * G.se3_kr) > 1.0


def test_se3_is_selectable_everywhere_a_controller_is_named():
    assert "se3" in quadctl.CONTROLLERS
    c = quadctl.Controller("se3", rate_hz=500)
    assert (c.name, c.rate_hz) == ("se3", 500.0)
    state = np.array(HELIX.initial_state)
    u = c.update(0.0, state, quadctl.sample_reference(HELIX.trajectory, 0.0))
    assert u.shape == (4,) and np.isfinite(u).all()
    d = c.diagnostics()
    assert d["w_norm"] == 0.0 and np.all(d["f_hat"] == 0.0)
    short = HELIX.replace(duration=1.0)
    batch = quadctl.batch.simulate([short, short], controller=["se3", "pd-intsmc"], workers=1)
    assert list(batch.table["controller"]) == ["se3", "pd-intsmc"]
    assert list(batch.table["status"]) == ["completed", "completed"]
    single = quadctl.simulate(short, "se3").metrics["pos_rms_total"]
    assert batch.table["pos_rms_total"][0] == single
