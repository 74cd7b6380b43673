"""Tests of the pure-Python reference implementation (python/quadctl/reference).

Model properties (paper-notes.md), the integrator's order, the mixer, the RBF basis, the noise
generator, the trajectories, the controllers' building blocks and the closed loop
(docs/algorithm.md). Every tolerance is stated next to the assertion that uses it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadctl.errors import ParameterError
from quadctl.model.labels import FLAG_PHI_CLAMP, FLAG_THETA_CLAMP, FLAG_THRUST_FLOOR
from quadctl.model.params import Gains, QuadParams
from quadctl.model.scenario import Axis, Disturbances, Harmonic, Noise, Scenario, Waypoints
from quadctl.reference import (
    CONTROLLERS,
    body_moment_to_tau,
    body_rate_matrix,
    coriolis_matrix,
    inverse_mixer,
    make_controller,
    mass_matrix,
    mixer,
    rotation_matrix,
    simulate,
    state_derivative,
    tau_to_body_moment,
    thrust_direction,
    uncertainty,
)
from quadctl.reference.closed_loop import disturbance_steps, envelope_violation
from quadctl.reference.controllers import (
    CommandFilter,
    rbf_basis,
    sigmoid,
    sigmoid_derivative,
    thrust_and_attitude,
)
from quadctl.reference.integrator import rk4_period, rk4_step
from quadctl.reference.noise import noise_block, normal, splitmix64, uniform
from quadctl.reference.trajectory import WaypointSampler, sample

P = QuadParams()
G = Gains()
RATE = 1000.0


# --- helpers -------------------------------------------------------------------------------


def random_rotational_state(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Euler angles well inside the envelope and rates of a few rad/s."""
    rng = np.random.default_rng(seed)
    eta = rng.uniform([-1.2, -1.2, -3.0], [1.2, 1.2, 3.0])
    eta_d = rng.uniform(-3.0, 3.0, 3)
    return eta, eta_d


def mass_matrix_rate(eta: np.ndarray, eta_d: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """``Mdot = d/dt M(eta(t))`` by a central difference along ``eta_d``."""
    return (mass_matrix(eta + step * eta_d, P) - mass_matrix(eta - step * eta_d, P)) / (2.0 * step)


EXAMPLE_41_TRAJECTORY = Harmonic(
    omega=math.pi / 20, x=Axis(a=0.5), y=Axis(b=0.5), z=Axis(offset=3.0, a=-2.0), psi=Axis(b=1.0)
)
EXAMPLE_43_TRAJECTORY = Harmonic(
    omega=0.5, x=Axis(a=0.5), y=Axis(b=0.5), z=Axis(offset=1.0, rate=0.1), psi=Axis(offset=math.pi / 3)
)
EXAMPLE_41_ONSETS = (5.0, 15.0, 25.0, 10.0, 20.0, 30.0)
WAYPOINTS = Waypoints(
    points=((0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 1.0, 0.5), (1.0, 1.0, 2.0, 0.5), (0.0, 1.0, 1.0, -0.2)),
    durations=(4.0, 3.0, 5.0),
)


def example_41(duration: float = 10.0, **changes: object) -> Scenario:
    """Example 4.1 built by hand: circle, 5 N / 5 N m steps, uncertainty on.

    ``Scenario`` rejects a non-zero disturbance whose onset lies beyond the flight, so a short
    flight keeps only the channels whose onset is within it (for 10 s: D_xi_x from 5 s, and
    D_eta_1 from 10 s, which acts on no integrated period).
    """
    magnitude = tuple(5.0 if onset <= duration else 0.0 for onset in EXAMPLE_41_ONSETS)
    scenario = Scenario(
        name="example-4.1",
        trajectory=EXAMPLE_41_TRAJECTORY,
        initial_state=(0.45, 0.05, 0.45, 0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        duration=duration,
        disturbances=Disturbances(magnitude=magnitude, onset=EXAMPLE_41_ONSETS),
        uncertainty=True,
    )
    return scenario.replace(**changes) if changes else scenario


# --- dynamics ------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_rotation_matrix_is_a_rotation_and_its_third_column_is_the_thrust_direction(seed):
    eta, _ = random_rotational_state(seed)
    r = rotation_matrix(eta)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(r[:, 2], thrust_direction(eta), atol=1e-15)
    # ZYX composition R = Rz(psi) Ry(theta) Rx(phi) of eq. (2).
    phi, theta, psi = eta
    rx = np.array([[1, 0, 0], [0, math.cos(phi), -math.sin(phi)], [0, math.sin(phi), math.cos(phi)]])
    ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_mass_matrix_is_w_transpose_i_w_with_the_documented_determinant(seed):
    eta, _ = random_rotational_state(seed)
    phi, theta, _ = eta
    # Body rates from Euler rates: omega = W_BE^-1 eta_d (inverse of eq. 3).
    w_inv = np.array(
        [
            [1.0, 0.0, -math.sin(theta)],
            [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
            [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)],
        ]
    )
    inertia = np.diag([P.ixx, P.iyy, P.izz])
    m = mass_matrix(eta, P)
    np.testing.assert_allclose(m, w_inv.T @ inertia @ w_inv, atol=1e-17)
    np.testing.assert_allclose(m, m.T, atol=0.0)
    assert np.linalg.det(m) == pytest.approx(P.ixx * P.iyy * P.izz * math.cos(theta) ** 2, rel=1e-10)
    assert np.all(np.linalg.eigvalsh(m) > 0.0)


@pytest.mark.parametrize("seed", range(5))
def test_body_rate_matrix_gives_the_rotation_rate_in_the_body_frame(seed):
    """The definition of the body rates: ``[omega_b]x = R^T dR/dt``, here along ``eta + t eta_d``."""
    eta, eta_d = random_rotational_state(seed)
    step = 1e-6
    r_dot = (rotation_matrix(eta + step * eta_d) - rotation_matrix(eta - step * eta_d)) / (2.0 * step)
    skew = rotation_matrix(eta).T @ r_dot
    np.testing.assert_allclose(skew, -skew.T, atol=1e-9)
    omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    # Central difference with step 1e-6 on entries of order 1: good to ~1e-10.
    np.testing.assert_allclose(body_rate_matrix(eta) @ eta_d, omega, atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_body_moment_and_generalized_torque_round_trip(seed):
    eta, eta_d = random_rotational_state(seed)
    m_b = np.random.default_rng(100 + seed).uniform(-1.0, 1.0, 3)
    w = body_rate_matrix(eta)
    tau = body_moment_to_tau(eta, m_b)
    np.testing.assert_allclose(tau, w.T @ m_b, atol=1e-16)
    # cond(W) ~ 1 / cos(theta) <= 3 here: the round trip is exact to a few ulps.
    np.testing.assert_allclose(tau_to_body_moment(eta, tau), m_b, atol=1e-15)
    # The power of a moment is the same in both coordinates: tau . eta_d = M_b . omega_b.
    assert tau @ eta_d == pytest.approx(m_b @ (w @ eta_d), abs=1e-14)


@pytest.mark.parametrize("seed", range(8))
def test_mdot_minus_2c_is_skew_symmetric(seed):
    eta, eta_d = random_rotational_state(seed)
    n = mass_matrix_rate(eta, eta_d) - 2.0 * coriolis_matrix(eta, eta_d, P)
    # Entries are ~ I * rate ~ 1e-2; the central difference (step 1e-6) is good to ~1e-11.
    assert np.abs(n + n.T).max() < 1e-9
    assert np.abs(n).max() > 1e-4  # the property is not satisfied trivially


@pytest.mark.parametrize("seed", range(8))
def test_coriolis_term_equals_the_christoffel_form(seed):
    eta, eta_d = random_rotational_state(seed)
    step = 1e-6

    def kinetic(e: np.ndarray) -> float:
        return float(eta_d @ mass_matrix(e, P) @ eta_d)

    grad = np.array([(kinetic(eta + step * u) - kinetic(eta - step * u)) / (2.0 * step) for u in np.eye(3)])
    expected = mass_matrix_rate(eta, eta_d) @ eta_d - 0.5 * grad
    actual = coriolis_matrix(eta, eta_d, P) @ eta_d
    # |C eta_d| ~ 1e-1 here; the finite differences are accurate to ~1e-10.
    np.testing.assert_allclose(actual, expected, atol=1e-9)
    assert np.abs(actual).max() > 1e-3


@pytest.mark.parametrize("eta_d0", [(1.0, 0.5, 0.8), (-2.0, 1.0, 0.3), (0.3, -0.7, 2.0)])
def test_free_rotation_conserves_kinetic_energy(eta_d0):
    state = np.array([0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0, *eta_d0])

    def energy(s: np.ndarray) -> float:
        return 0.5 * float(s[9:12] @ mass_matrix(s[3:6], P) @ s[9:12])

    def rhs(t, s):
        return state_derivative(t, s, P.m * P.g, (0.0, 0.0, 0.0), P)

    e0 = energy(state)
    s = state
    dt, steps = 1e-3, 3000
    worst = 0.0
    for k in range(steps):
        s = rk4_step(rhs, k * dt, s, dt)
        worst = max(worst, abs(energy(s) - e0) / e0)
    assert abs(s[4]) < 1.3  # stayed clear of the Euler singularity
    assert np.abs(s[9:12] - state[9:12]).max() > 0.01  # the rates did change (the coupling acted)
    # RK4 at 1 ms on rates of ~2 rad/s: local error ~ (dt w)^5 ~ 1e-14; 3 s of it stays below 1e-9.
    assert worst < 1e-9


def test_rk4_is_fourth_order_on_the_plant():
    """Halving dt divides the error at t = 1 s by ~16 (uncertainty on, so the stage times matter)."""
    s0 = np.array([0.3, -0.2, 1.0, 0.2, -0.1, 0.4, 0.5, 0.1, -0.3, 1.0, -0.5, 0.7])
    thrust, tau = 1.1 * P.m * P.g, (2e-3, -1e-3, 5e-4)

    def rhs(t, s):
        return state_derivative(t, s, thrust, tau, P, (0.5, -0.2, 0.1), (1e-3, 0.0, -1e-3), True)

    def integrate(n: int) -> np.ndarray:
        return rk4_period(rhs, 0.0, s0, 1.0, n)

    exact = integrate(1600)
    errors = [np.abs(integrate(n) - exact).max() for n in (25, 50, 100)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for ratio in ratios:
        assert 13.0 < ratio < 19.0, (errors, ratios)


def test_state_derivative_hover_disturbance_and_uncertainty():
    level = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    hover = state_derivative(0.0, level, P.m * P.g, (0.0, 0.0, 0.0), P)
    np.testing.assert_allclose(hover, np.zeros(12), atol=1e-15)

    moving = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.5, -0.5, 0.25, 0.1, 0.2, 0.3])
    t = 0.7
    d = state_derivative(t, moving, P.m * P.g, (0.0, 0.0, 0.0), P, force=(1.0, -2.0, 0.5), uncertainty=True)
    delta = uncertainty(t, moving)
    np.testing.assert_allclose(delta, [1.5 + math.sin(t), 1.5 + math.sin(t), 3.25 + math.sin(t)], atol=1e-15)
    np.testing.assert_allclose(d[0:6], moving[6:12], atol=0.0)
    np.testing.assert_allclose(d[6:9], -delta - np.array([1.0, -2.0, 0.5]) / P.m, atol=1e-14)

    # Rotation at rest: M eta_dd = tau - D_eta.
    tau, torque = np.array([0.01, -0.02, 0.005]), np.array([0.002, 0.0, -0.001])
    tilted = np.array([0.0, 0.0, 0.0, 0.3, -0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    d = state_derivative(0.0, tilted, 0.0, tau, P, torque=torque)
    np.testing.assert_allclose(mass_matrix(tilted[3:6], P) @ d[9:12], tau - torque, atol=1e-15)
    np.testing.assert_allclose(d[6:9], [0.0, 0.0, -P.g], atol=1e-15)


def test_mixer_round_trip_and_hover():
    rng = np.random.default_rng(3)
    for _ in range(10):
        omega_sq = rng.uniform(1e5, 1.4e6, 4)
        np.testing.assert_allclose(inverse_mixer(mixer(omega_sq, P), P), omega_sq, rtol=1e-12)
        control = np.array([rng.uniform(2.0, 15.0), *rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.05, 0.05)])
        np.testing.assert_allclose(mixer(inverse_mixer(control, P), P), control, rtol=1e-12, atol=1e-15)
    hover = inverse_mixer([P.m * P.g, 0.0, 0.0, 0.0], P)
    np.testing.assert_allclose(hover, np.full(4, P.m * P.g / (4 * P.b)), rtol=1e-15)
    assert math.sqrt(hover[0]) == pytest.approx(780.39, abs=0.01)  # rad/s, below omega_max = 1200
    # eq. (1) by hand: only rotor 1 spinning.
    np.testing.assert_allclose(mixer([1e6, 0, 0, 0], P), [P.b * 1e6, P.d * P.b * 1e6, 0.0, P.kappa * 1e6])


# --- noise ---------------------------------------------------------------------------------


def test_splitmix64_reference_values():
    # The published splitmix64 sequence for seed 1234567 (state advanced by the golden gamma).
    gamma = 0x9E3779B97F4A7C15
    expected = [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431]
    assert [splitmix64((1234567 + n * gamma) % 2**64) for n in range(4)] == expected
    assert splitmix64(0) == 0xE220A8397B1DCDAF


@pytest.mark.parametrize("seed", [0, 1, 42, 2**63 + 12345, 2**64 - 1])
def test_noise_block_equals_scalar_normal_bit_for_bit(seed):
    block = noise_block(seed, 257)
    scalar = np.array([[normal(seed, k, c) for c in range(6)] for k in range(257)])
    assert block.shape == (257, 6)
    assert np.array_equal(block, scalar)
    # Random access: a period's noise does not depend on how many periods are drawn.
    assert np.array_equal(noise_block(seed, 3), block[:3])


def test_noise_statistics_and_seeding():
    draws = noise_block(7, 100_000 // 6 + 1).ravel()[:100_000]
    # Standard error of the mean: 1/sqrt(1e5) = 0.0032; of the sd: 1/sqrt(2e5) = 0.0022. Bounds ~4.5 sigma.
    assert abs(draws.mean()) < 0.015
    assert abs(draws.std() - 1.0) < 0.01
    assert abs(np.mean(np.abs(draws) < 1.0) - 0.6827) < 0.01
    for c in range(6):  # every channel is standard normal, the cos and sin halves alike
        column = noise_block(7, 20_000)[:, c]
        assert abs(column.mean()) < 0.035 and abs(column.std() - 1.0) < 0.025
    assert np.array_equal(noise_block(7, 50), noise_block(7, 50))
    assert not np.any(noise_block(7, 50) == noise_block(8, 50))
    u = [uniform(7, i) for i in range(1000)]
    assert min(u) >= 0.0 and max(u) < 1.0


# --- RBF network, sigmoid, command filter, attitude mapping --------------------------------


@pytest.mark.parametrize(
    "x_in, expected",
    [
        # ||X - c_j||^2 / sigma^2 = 15 c_j^2 / 25 = 0.6 c_j^2.
        ([0.0] * 15, [0.2592402606, 0.5488116361, 0.8607079764, 1.0, 0.8607079764, 0.5488116361, 0.2592402606]),
        # 0.6 (0.5 - c_j)^2.
        ([0.5] * 15, [0.0907179533, 0.2592402606, 0.5488116361, 0.8607079764, 1.0, 0.8607079764, 0.5488116361]),
        # ((1 - c_j)^2 + 14 c_j^2) / 25: exp(-0.04) for c = 0, exp(-0.56) for c = 1.
        ([1.0] + [0.0] * 14, [None, None, None, 0.9607894392, None, 0.5712090638, None]),
    ],
)
def test_rbf_basis_hand_values(x_in, expected):
    p = rbf_basis(x_in, G.centers, G.sigma)
    assert len(p) == 7
    for value, want in zip(p, expected, strict=True):
        if want is not None:
            assert value == pytest.approx(want, abs=1e-10)


def test_sigmoid_is_tanh_of_half_and_saturates():
    for a in (10.0, 500.0):
        for x in (-2000.0, -30.0, -1.0, 0.0, 0.5, 7.0, 1500.0):
            assert sigmoid(x, a) == pytest.approx(math.tanh(x / (2 * a)), abs=1e-15)
            step = 1e-4 * a
            fd = (sigmoid(x + step, a) - sigmoid(x - step, a)) / (2 * step)
            assert sigmoid_derivative(x, a) == pytest.approx(fd, rel=1e-6, abs=1e-12)
    assert sigmoid(-1e6, 10.0) == -1.0  # exp overflows: the IEEE limit, not an exception
    assert sigmoid(1e6, 10.0) == 1.0


def test_command_filter_initialization_and_steps():
    f = CommandFilter(wn=50.0, zeta=1.0, h=1e-3)
    assert f.update(0.3) == (0.3, 0.0, 0.0)  # first update: at rest on the input
    r0, r1, r2 = f.update(0.5)  # 2500 * 0.2 = 500; then yd = 0.5, y = 0.3005
    assert (r0, r1) == (0.3, 0.0) and r2 == pytest.approx(500.0, abs=1e-12)
    r0, r1, r2 = f.update(0.5)  # 2500 * 0.1995 - 100 * 0.5
    assert r0 == pytest.approx(0.3005, abs=1e-15) and r1 == pytest.approx(0.5, abs=1e-15)
    assert r2 == pytest.approx(448.75, abs=1e-9)
    for _ in range(400):  # 0.4 s = 20 / wn: critically damped, settled
        r0, r1, r2 = f.update(0.5)
    assert r0 == pytest.approx(0.5, abs=1e-6) and abs(r1) < 1e-4
    f.reset()
    assert f.update(-0.2) == (-0.2, 0.0, 0.0)


@pytest.mark.parametrize(
    "phi, theta, psi, thrust", [(0.1, -0.2, 0.3, 8.0), (-0.4, 0.3, -2.0, 12.0), (0.0, 0.0, 1.0, 5.0)]
)
def test_thrust_and_attitude_inverts_the_thrust_direction(phi, theta, psi, thrust):
    """With ``a = (T/m) R(eta) e3`` and the measured angles equal to eta, eq. (25) returns eta and T."""
    accel = thrust / P.m * thrust_direction((phi, theta, psi))
    t_out, phi_c, theta_c, flags = thrust_and_attitude(accel, phi, theta, psi, P.m, 0.05 * P.m * P.g)
    assert flags == 0
    assert t_out == pytest.approx(thrust, rel=1e-13)
    assert phi_c == pytest.approx(phi, abs=1e-13) and theta_c == pytest.approx(theta, abs=1e-13)


def test_thrust_and_attitude_flags():
    thrust_min = 0.05 * P.m * P.g
    t_out, _, _, flags = thrust_and_attitude((0.0, 0.0, -3.0), 0.0, 0.0, 0.0, P.m, thrust_min)
    assert t_out == thrust_min and flags == FLAG_THRUST_FLOOR
    _, phi_c, _, flags = thrust_and_attitude((0.0, 50.0, 1.0), 0.0, 0.0, 0.0, P.m, thrust_min)
    assert flags & FLAG_PHI_CLAMP and phi_c == pytest.approx(-math.pi / 2)
    _, _, theta_c, flags = thrust_and_attitude((50.0, 0.0, 1.0), 0.0, 0.0, 0.0, P.m, thrust_min)
    assert flags == FLAG_THETA_CLAMP and theta_c == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_controller_holds_hover_at_rest_on_the_reference(name):
    ctrl = make_controller(name, P, G, RATE)
    state = np.array([1.0, -0.5, 2.0, 0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    ref = np.array([1.0, -0.5, 2.0, 0, 0, 0, 0, 0, 0, 0.4, 0.0, 0.0])
    for _ in range(3):
        u = ctrl.update(0.0, state, ref)
        np.testing.assert_allclose(u, [P.m * P.g, 0.0, 0.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(ctrl.eta_r, [0.0, 0.0, 0.4], atol=1e-15)
    assert ctrl.flags == 0


def test_controller_first_update_diagnostics():
    """Filter initialised on the command; RBFNN output zero before the first adaptation step."""
    ctrl = make_controller("rbfnn-intsmc", P, G, RATE)
    state = np.array([0.45, 0.05, 0.45, 0.1, 0.1, 0.1, 0, 0, 0, 0, 0, 0])
    ref = sample(EXAMPLE_41_TRAJECTORY, 0.0)
    ctrl.update(0.0, state, ref)
    np.testing.assert_array_equal(ctrl.f_hat, np.zeros(3))
    assert ctrl.eta_r[0] == ctrl.phi_c and ctrl.eta_r[1] == ctrl.theta_c and ctrl.eta_r[2] == ref[9]
    np.testing.assert_array_equal(ctrl.eta_r_d[:2], [0.0, 0.0])
    assert ctrl.w_norm > 0.0  # weights adapted once: h * A * p * gamma^T
    ctrl.update(0.001, state, ref)
    assert np.abs(ctrl.f_hat).max() > 0.0
    ctrl.reset()
    assert ctrl.w_norm == 0.0 and np.all(ctrl.weights == 0.0)


# Level hover at the reference position, yaw 0.3 rad off a yaw reference moving at 0.2 rad/s:
# the translational laws command a = g e3, so phi_c = theta_c = 0 and only the yaw loop acts.
YAW_STATE = np.array([1.0, -0.5, 2.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
YAW_REF = np.array([1.0, -0.5, 2.0, 0, 0, 0, 0, 0, 0, 0.0, 0.2, 0.1])  # psi_r, psi_r_d, psi_r_dd


def test_intsmc_yaw_torque_by_hand():
    """Sections 9.5-9.6 at eta = eta_d = 0 (M = diag(I), C = 0), sig_a(x) = tanh(x / 2a)."""
    ctrl = make_controller("pd-intsmc", P, G, RATE)
    u = ctrl.update(0.0, YAW_STATE, YAW_REF)
    e = -0.3  # psi_r - psi; the integrals are zero on the first update
    v = 0.2 + 100.0 * e + 5.0 * math.tanh(e / 1000.0)
    sig_d = (1.0 - math.tanh(e / 1000.0) ** 2) / 1000.0
    v_d = 0.1 + 100.0 * 0.2 + 5.0 * sig_d * (0.2 + 100.0 * e)
    tau3 = P.izz * v_d + 25.0 * math.tanh(v / 20.0) + 20.0 * P.izz * v
    np.testing.assert_allclose(u, [P.m * P.g, 0.0, 0.0, tau3], rtol=1e-13, atol=1e-15)
    # The integrals advanced by one period with the errors of this update.
    assert ctrl.int_w[2] == pytest.approx(1e-3 * e, rel=1e-15)
    assert ctrl.int_n[2] == pytest.approx(1e-3 * v, rel=1e-15)


@pytest.mark.parametrize("name, w3", [("bs-nlhinf", 0.0), ("intbs-nlhinf", 50.0)])
def test_nonlinear_hinf_yaw_torque_by_hand(name, w3):
    """Section 11 at eta = eta_d = 0: X = diag(1 / (wu^2 I_i)), e = 0.3, ed = -0.2, z = h e after one update."""
    ctrl = make_controller(name, P, G, RATE)
    e, ed, h = 0.3, -0.2, 1e-3
    k = math.sqrt(20.0**2 + 2.0 * 1.0 * w3) / 1.0
    x33 = 1.0 / (0.5**2 * P.izz)
    k_d, k_p, k_i = k + x33, w3 + k * x33, w3 * x33
    first = ctrl.update(0.0, YAW_STATE, YAW_REF)
    np.testing.assert_allclose(first, [P.m * P.g, 0, 0, P.izz * 0.1 - P.izz * (k_d * ed + k_p * e)], rtol=1e-13)
    second = ctrl.update(h, YAW_STATE, YAW_REF)
    expected = P.izz * 0.1 - P.izz * (k_d * ed + k_p * e + k_i * h * e)
    assert second[3] == pytest.approx(expected, rel=1e-13)
    assert (second[3] != first[3]) == (w3 > 0)


def test_se3_yaw_torque_by_hand():
    """Section 12, level at the reference position: F = m g e3, R_d = I (psi_r = 0), so
    e_R = [0, 0, sin 0.3], w_d = [0, 0, 0.2], e_w = -w_d, and tau = M_b at zero roll and pitch."""
    ctrl = make_controller("se3", P, G, RATE)
    u = ctrl.update(0.0, YAW_STATE, YAW_REF)
    tau3 = P.izz * (-G.se3_kr * math.sin(0.3) + G.se3_kw * 0.2)
    np.testing.assert_allclose(u, [P.m * P.g, 0.0, 0.0, tau3], rtol=1e-14, atol=1e-16)
    np.testing.assert_array_equal(ctrl.eta_r, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(ctrl.eta_r_d, [0.0, 0.0, 0.2])
    np.testing.assert_array_equal(ctrl.eta_r_dd, [0.0, 0.0, 0.1])
    assert (ctrl.phi_c, ctrl.theta_c, ctrl.w_norm, ctrl.flags) == (0.0, 0.0, 0.0, 0)


def test_se3_roll_by_hand():
    """Rolled by 0.2 rad at rest on a hover reference: u1 = F . R e3 = m g cos(0.2),
    e_R = [sin 0.2, 0, 0], M_b = [-Ixx kR sin 0.2, 0, 0], and at theta = 0 W^T leaves it as it is."""
    ctrl = make_controller("se3", P, G, RATE)
    state = np.array([1.0, -0.5, 2.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    ref = np.array([1.0, -0.5, 2.0, 0, 0, 0, 0, 0, 0, 0.0, 0.0, 0.0])
    u = ctrl.update(0.0, state, ref)
    expected = [P.m * P.g * math.cos(0.2), -P.ixx * G.se3_kr * math.sin(0.2), 0.0, 0.0]
    np.testing.assert_allclose(u, expected, rtol=1e-14, atol=1e-16)
    # Rotors cannot pull: far above the reference the thrust is floored and flagged.
    ctrl.update(0.0, state + np.eye(12)[2] * 5.0, ref)
    assert ctrl.flags == FLAG_THRUST_FLOOR


def test_backstepping_desired_accelerations_by_hand():
    """With k1 = 4, k2 = 11, lambda = 2 and the vehicle at rest: bs gives a = (1 + k1 k2) e1 = 45 e1;
    intbs gives 47 e1, then (47 + 22 h) e1 once chi = h e1."""
    h = 1e-3
    state = [0.0] * 12
    ref = [0.1, -0.2, 0.3] + [0.0] * 9
    e1 = np.array([0.1, -0.2, 0.3])
    ge3 = np.array([0.0, 0.0, P.g])
    g = dataclasses.replace(G, bs_k1=4.0, bs_k2=11.0, bs_lambda=2.0)
    bs = make_controller("bs-nlhinf", P, g, RATE)
    np.testing.assert_allclose(bs.desired_acceleration(state, ref), 45.0 * e1 + ge3, rtol=1e-14)
    moving = state[:6] + [0.5, 0.0, -0.5] + [0.0] * 3  # velocity error -xi_d: (k1 + k2) (-xi_d)
    np.testing.assert_allclose(
        bs.desired_acceleration(moving, ref), 45.0 * e1 - 15.0 * np.array([0.5, 0.0, -0.5]) + ge3, rtol=1e-14
    )
    intbs = make_controller("intbs-nlhinf", P, g, RATE)
    np.testing.assert_allclose(intbs.desired_acceleration(state, ref), 47.0 * e1 + ge3, rtol=1e-14)
    np.testing.assert_allclose(intbs.desired_acceleration(state, ref), (47.0 + 22.0 * h) * e1 + ge3, rtol=1e-14)


def test_rbfnn_adaptation_by_hand():
    """eq. (21) by explicit Euler: after one update W = h A p gamma^T, so the next f_hat = h A |p|^2 gamma."""
    ctrl = make_controller("rbfnn-intsmc", P, G, RATE)
    state = np.zeros(12)
    ref = np.array([0.1, -0.2, 0.3, 0.05, 0.0, -0.05, 0, 0, 0, 0, 0, 0])
    gamma = ref[3:6] + 3.0 * ref[0:3]  # ed + lam e with e = xi_r, ed = xi_r_d
    p = np.array(rbf_basis(list(ref[0:3]) + list(ref[3:6]) + list(ref[0:9]), G.centers, G.sigma))
    ctrl.update(0.0, state, ref)
    np.testing.assert_allclose(ctrl.weights, 1e-3 * 100.0 * np.outer(p, gamma), rtol=1e-14)
    ctrl.update(1e-3, state, ref)
    np.testing.assert_allclose(ctrl.f_hat, 1e-3 * 100.0 * (p @ p) * gamma, rtol=1e-13)
    assert ctrl.w_norm == pytest.approx(2e-3 * 100.0 * np.linalg.norm(p) * np.linalg.norm(gamma), rel=1e-13)


def test_unknown_controller_name_lists_the_allowed_names():
    with pytest.raises(ParameterError) as info:
        make_controller("pid", P, G, RATE)
    for name in ("rbfnn-intsmc", "pd-intsmc", "bs-nlhinf", "intbs-nlhinf", "se3"):
        assert name in str(info.value)
    with pytest.raises(ParameterError):
        simulate(example_41(1.0), "RBFNN-IntSMC")


# --- trajectories --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "traj", [EXAMPLE_41_TRAJECTORY, EXAMPLE_43_TRAJECTORY, WAYPOINTS], ids=["4.1", "4.3", "waypoints"]
)
@pytest.mark.parametrize("t", [0.37, 2.5, 5.9, 8.01, 11.3, 17.0])
def test_trajectory_derivatives_match_finite_differences(traj, t):
    step = 1e-5
    r, rp, rm = sample(traj, t), sample(traj, t + step), sample(traj, t - step)
    position = [0, 1, 2, 9]
    velocity = [3, 4, 5, 10]
    acceleration = [6, 7, 8, 11]
    # Central differences: truncation ~ step^2 * (third derivative) and rounding ~ 1e-16 / step.
    np.testing.assert_allclose((rp[position] - rm[position]) / (2 * step), r[velocity], atol=1e-8)
    np.testing.assert_allclose((rp[velocity] - rm[velocity]) / (2 * step), r[acceleration], atol=1e-7)


def test_example_41_reference_values():
    r = sample(EXAMPLE_41_TRAJECTORY, 10.0)  # quarter period: w t = pi/2
    np.testing.assert_allclose(r[[0, 1, 2, 9]], [0.0, 0.5, 3.0, 1.0], atol=1e-15)
    w = math.pi / 20
    np.testing.assert_allclose(r[[3, 4, 5, 10]], [-0.5 * w, 0.0, 2.0 * w, 0.0], atol=1e-15)


def test_waypoints_join_continuously_at_rest():
    sampler = WaypointSampler(WAYPOINTS)
    assert sampler.starts == [0.0, 4.0, 7.0, 12.0]
    for i, t_join in enumerate(sampler.starts):
        at = sampler(t_join)
        before = sampler(t_join - 1e-9)
        np.testing.assert_allclose(at[[0, 1, 2, 9]], WAYPOINTS.points[i], atol=1e-15)
        np.testing.assert_allclose(before[[0, 1, 2, 9]], WAYPOINTS.points[i], atol=1e-8)  # continuity
        np.testing.assert_allclose(at[[3, 4, 5, 10]], 0.0, atol=1e-15)  # rest at every point
        np.testing.assert_allclose(before[[3, 4, 5, 10]], 0.0, atol=1e-7)
        np.testing.assert_allclose(at[[6, 7, 8, 11]], 0.0, atol=1e-12)
    np.testing.assert_array_equal(sampler(-1.0), sampler(0.0))
    np.testing.assert_array_equal(sampler(100.0), sampler(12.0))
    mid = sampler(5.5)  # half-way along segment 2: sigma(1/2) = 1/2, peak speed 15/8 * |dP| / T
    np.testing.assert_allclose(mid[[0, 1, 2, 9]], [1.0, 0.5, 1.5, 0.5], atol=1e-15)
    np.testing.assert_allclose(mid[[3, 4, 5]], [0.0, 1.875 / 3.0, 1.875 / 3.0], atol=1e-15)


# --- closed loop ---------------------------------------------------------------------------

KEYS_SHAPES = {
    "t": (),
    "state": (12,),
    "reference": (12,),
    "control": (4,),
    "f_hat": (3,),
    "w_norm": (),
    "attitude_command": (2,),
    "eta_r_dd": (3,),
    "flags": (),
    "noise": (6,),
}


@pytest.fixture(scope="module")
def example_41_flights():
    scenario = example_41(10.0)
    return scenario, {name: simulate(scenario, name) for name in ("rbfnn-intsmc", "pd-intsmc")}


def test_example_41_short_flight_completes_with_the_right_shapes(example_41_flights):
    scenario, flights = example_41_flights
    n = scenario.steps + 1
    assert n == 10_001
    for result in flights.values():
        assert result["status"] == "completed" and result["message"] == ""
        assert result["t_end"] == 10.0
        for key, tail in KEYS_SHAPES.items():
            assert result[key].shape == (n, *tail), key
            assert np.all(np.isfinite(result[key])), key
        assert result["flags"].dtype == np.uint8
        np.testing.assert_array_equal(result["t"], np.arange(n) * scenario.period)  # t_k = k * h
        np.testing.assert_array_equal(result["state"][0], scenario.initial_state)
        np.testing.assert_array_equal(result["noise"], 0.0)
        # reference layout [xi_r, eta_r, xi_r_d, eta_r_d]
        r0 = sample(scenario.trajectory, 0.0)
        np.testing.assert_array_equal(result["reference"][0, [0, 1, 2, 6, 7, 8]], r0[0:6])
        assert result["reference"][0, 5] == r0[9] and result["reference"][0, 11] == r0[10]
        np.testing.assert_array_equal(result["reference"][0, 3:5], result["attitude_command"][0])


def test_example_41_position_error_after_5_s(example_41_flights):
    """Measured (1 kHz, 10 s): max |xi_r - xi| over t >= 5 s is 0.035 m for RBFNN/IntSMC (peak
    0.13 s after the 5 N step on x) and 0.19 m for PD/IntSMC. Without compensation a 5 N force on
    0.74 kg leaves a steady offset of (5 / 0.74) / (kv lam) = 6.76 / 45 = 0.15 m, which the
    PD baseline shows and the network removes; the bound 0.06 m sits between the two with margin.
    """
    _, flights = example_41_flights
    errors = {}
    for name, result in flights.items():
        after = result["t"] >= 5.0
        errors[name] = np.linalg.norm(result["reference"][after, 0:3] - result["state"][after, 0:3], axis=1)
    assert errors["rbfnn-intsmc"].max() < 0.06
    assert errors["rbfnn-intsmc"][-1] < 0.01  # re-converged 5 s after the step
    assert errors["pd-intsmc"].max() > 0.12  # the uncompensated offset
    assert errors["pd-intsmc"][-1] > 0.12
    att = flights["rbfnn-intsmc"]["reference"][1000:, 3:6] - flights["rbfnn-intsmc"]["state"][1000:, 3:6]
    assert np.abs(att).max() < 0.01  # attitude tracks its (filtered) reference after 1 s


def test_recorded_flight_replays_step_by_step(example_41_flights):
    """The record is self-consistent: a fresh controller fed the recorded states reproduces the
    recorded controls exactly, and one RK4 period with the held control and disturbances maps
    each recorded state to the next."""
    scenario, flights = example_41_flights
    result = flights["rbfnn-intsmc"]
    ctrl = make_controller("rbfnn-intsmc", scenario.params, scenario.gains_for("rbfnn-intsmc"), scenario.rate_hz)
    h = scenario.period
    for k in range(5100):  # across the x-force onset at t = 5 s
        t = k * h
        u = ctrl.update(t, result["state"][k], sample(scenario.trajectory, t))
        assert np.array_equal(u, result["control"][k])
        if k in (0, 1, 4999, 5000, 5099):
            steps = disturbance_steps(scenario, t)
            assert steps[0] == (5.0 if k >= 5000 else 0.0)

            def rhs(time, x, u=u, steps=steps):
                return state_derivative(
                    time, x, u[0], u[1:], scenario.params, steps[:3], steps[3:], scenario.uncertainty
                )

            nxt = rk4_period(rhs, t, result["state"][k], h, 1)
            assert np.array_equal(nxt, result["state"][k + 1])


def test_replay_with_noise_and_without_uncertainty():
    """Each period integrates the held control with D = steps + sd * n(seed, k, c) and no Delta."""
    scenario = example_41(0.3, uncertainty=False, noise=Noise(sd=(1.0, 1.0, 1.0, 0.01, 0.01, 0.01), seed=5))
    result = simulate(scenario, "pd-intsmc")
    assert result["status"] == "completed"
    h = scenario.period
    for k in (0, 1, 150, 299):
        u = result["control"][k]
        d = np.array(disturbance_steps(scenario, k * h)) + result["noise"][k]

        def rhs(time, x, u=u, d=d):
            return state_derivative(time, x, u[0], u[1:], scenario.params, d[:3], d[3:], False)

        assert np.array_equal(rk4_period(rhs, k * h, result["state"][k], h, 1), result["state"][k + 1])


def test_non_finite_control_stops_the_flight_before_recording():
    # kv * gamma_z = 1e308 * 5.5 overflows: the thrust command is infinite at the first update.
    result = simulate(example_41(1.0, gains={"kv": 1e308, "lam": 10.0}), "pd-intsmc")
    assert result["status"] == "diverged" and "non-finite control" in result["message"]
    assert len(result["t"]) == 0 and result["state"].shape == (0, 12) and result["t_end"] == 0.0


def test_noise_is_recorded_scaled_and_applied():
    sd = (1.0, 0.5, 2.0, 0.01, 0.02, 0.03)
    base = example_41(0.5)
    noisy = simulate(base.replace(noise=Noise(sd=sd, seed=11)), "rbfnn-intsmc")
    quiet = simulate(base, "rbfnn-intsmc")
    assert noisy["status"] == "completed"
    np.testing.assert_array_equal(noisy["noise"][:-1], noise_block(11, 500) * np.array(sd))
    np.testing.assert_array_equal(noisy["noise"][-1], 0.0)
    assert np.abs(noisy["state"] - quiet["state"]).max() > 1e-6
    again = simulate(base.replace(noise=Noise(sd=sd, seed=11)), "rbfnn-intsmc")
    np.testing.assert_array_equal(again["state"], noisy["state"])


@pytest.mark.parametrize("name", ["bs-nlhinf", "intbs-nlhinf"])
def test_comparison_controllers_fly_example_41(name):
    result = simulate(example_41(6.0), name)
    assert result["status"] == "completed"
    np.testing.assert_array_equal(result["f_hat"], 0.0)
    np.testing.assert_array_equal(result["w_norm"], 0.0)
    err = np.linalg.norm(result["reference"][:, 0:3] - result["state"][:, 0:3], axis=1)
    # Measured: ~0.06 m (bs) / 0.04 m (intbs) over 2-5 s, before the step; the initial error is 0.555 m.
    assert err[0] > 0.55 and err[2000:5000].max() < 0.1


def test_substeps_change_little():
    one = simulate(example_41(2.0), "rbfnn-intsmc")
    four = simulate(example_41(2.0, substeps=4), "rbfnn-intsmc")
    diff = np.abs(one["state"] - four["state"]).max()
    assert 0.0 < diff < 1e-6  # RK4 at 1 ms is already converged to well below the 1e-8 m agreement target


@pytest.mark.parametrize(
    "changes, t_end_max",
    [
        ({"gains": {"k_n": 1e4}}, 0.01),  # k_n h = 10: the inner loop's Euler integral explodes at once
        ({"gains": {"k_n": 1900.0}}, 0.5),  # slower growth of the same instability
        ({"rate_hz": 20.0}, 0.1),  # k_w h = 5: the outer loop cannot be sampled at 20 Hz
        ({"rate_hz": 100.0}, 1.0),  # k_w h = 1: diverges within a few periods
    ],
)
def test_unstable_flights_stop_as_diverged(changes, t_end_max):
    scenario = example_41(3.0, **changes)
    result = simulate(scenario, "rbfnn-intsmc")
    assert result["status"] == "diverged"
    assert result["t_end"] < t_end_max < scenario.duration
    n = len(result["t"])
    assert 1 <= n < scenario.steps + 1
    assert result["t_end"] == result["t"][-1] == (n - 1) * scenario.period
    assert "envelope" in result["message"] and f"{result['t_end'] + scenario.period:.6g}" in result["message"]
    for key, tail in KEYS_SHAPES.items():
        assert result[key].shape == (n, *tail), key
        assert np.all(np.isfinite(result[key])), key
    assert envelope_violation(result["state"][-1]) == ""  # the offending state is not recorded


def test_envelope_check():
    ok = np.zeros(12)
    assert envelope_violation(ok) == ""
    for index, value, text in [(4, 1.5001, "|theta|"), (0, -1000.5, "|x|"), (11, 600.0, "|psid|"), (7, math.nan, "yd")]:
        s = ok.copy()
        s[index] = value
        assert text in envelope_violation(s)
    s = ok.copy()
    s[3] = 1.5  # on the bound is inside
    assert envelope_violation(s) == ""
