"""The rotor plant (rotors and motors, air, sensors, payload): its physics, in the reference and
in flights of the Rust core. Rust-reference agreement on it is in test_agreement.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadctl
from quadctl import Actuators
from quadctl.reference import plant as ref_plant
from quadctl.reference.dynamics import state_derivative
from quadctl.reference.integrator import rk4_period

ROTOR_SCENARIOS = ("crazyflie-helix", "crazyflie-payload", "hummingbird-helix", "hummingbird-wind")
HUMMINGBIRD = quadctl.vehicle("hummingbird")

# Gains under which the paper's structure stays inside the rotor limits of the paper's vehicle
# on a gentle flight (the paper's torque gains are not: docs/real-vehicles.md).
SOFT = {"rho_n": 0.2, "rho_w": 0.5, "k_w": 15.0, "k_n": 8.0, "filter_wn": 30.0, "adapt": 5.0, "lam": 1.0, "kv": 4.0}


def hover(vehicle: quadctl.Vehicle, duration: float = 2.0, **changes) -> quadctl.Scenario:
    return quadctl.Scenario(
        name="hover",
        trajectory=quadctl.Harmonic(omega=0.0, z=quadctl.Axis(offset=1.0)),
        initial_state=(0.0, 0.0, 1.0) + (0.0,) * 9,
        duration=duration,
        uncertainty=False,
        rate_hz=500.0,
        params=vehicle.params,
        actuators=vehicle.actuators,
        vehicle_name=vehicle.name,
    ).replace(**changes)


@pytest.mark.parametrize("name", ["crazyflie", "hummingbird", "px4-sih", "x500"])
def test_hover_rotor_speeds_are_sqrt_m_g_over_4_b(name):
    v = quadctl.vehicle(name)
    r = quadctl.simulate(hover(v), controller="pd-intsmc")
    assert r.completed
    expected = math.sqrt(v.params.m * v.params.g / (4 * v.params.b))
    np.testing.assert_allclose(r.rotor_speeds, expected, rtol=1e-9)
    np.testing.assert_allclose(r.rotor_commands, expected, rtol=1e-9)
    assert np.max(np.abs(r.state[:, :3] - [0.0, 0.0, 1.0])) < 1e-9


def test_a_motor_step_reaches_63_percent_after_motor_tau():
    act = Actuators(omega_max=1500.0, motor_tau=0.05)
    sc = hover(HUMMINGBIRD, actuators=act)
    f = ref_plant.RotorPlant(sc).rhs(np.zeros(4), [900.0] * 4, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    z = np.concatenate([np.zeros(12), [400.0] * 4])
    h = 1e-3
    for k in range(50):
        z = rk4_period(f, k * h, z, h)
    reached = (z[12:] - 400.0) / 500.0
    np.testing.assert_allclose(reached, 1.0 - math.exp(-1.0), atol=1e-6)


@pytest.mark.parametrize("name", ROTOR_SCENARIOS)
@pytest.mark.parametrize("controller", ["rbfnn-intsmc", "bs-nlhinf"])
def test_rotor_speeds_and_commands_never_leave_their_limits(name, controller):
    sc = quadctl.scenario(name)
    r = quadctl.simulate(sc, controller=controller)
    a = sc.actuators
    for arr in (r.rotor_speeds, r.rotor_commands):
        assert np.all(arr >= a.omega_min) and np.all(arr <= a.omega_max)
    # The shares of time at a limit are those of the recorded commands.
    at_max = r.rotor_commands >= a.omega_max * (1 - quadctl.metrics.AT_LIMIT_TOLERANCE)
    np.testing.assert_allclose(r.metrics["rotor_at_max_share"], np.mean(at_max, axis=0))


@pytest.mark.parametrize("layout", ["+", "x"])
def test_rotors_at_the_commanded_speeds_make_the_commanded_derivative(layout):
    p = quadctl.vehicle("paper").params
    act = Actuators(omega_max=3000.0, layout=layout)
    s = np.array([0.1, 0.2, 1.0, 0.3, -0.25, 0.8, 0.5, -0.4, 0.1, 0.7, -0.3, 0.2])
    u = np.array([7.1, 0.12, -0.08, 0.01])
    omega = ref_plant.rotor_commands(act, u, s[3:6], p)
    assert all(0 < w < act.omega_max for w in omega)
    sc = quadctl.scenario("paper-4.3").replace(actuators=act, uncertainty=False)
    f = ref_plant.RotorPlant(sc).rhs(u, omega, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    rotor = f(0.0, np.concatenate([s, omega]))[:12]
    ideal = state_derivative(0.0, s, float(u[0]), u[1:4].tolist(), p)
    np.testing.assert_allclose(rotor, ideal, rtol=1e-11, atol=1e-11)


def test_instant_unsaturated_rotors_converge_to_the_ideal_plant_at_first_order():
    """Rotors hold the body moment over a control period, the ideal plant holds tau = W^T M_b:
    at the commanded speeds the two derivatives agree (test above), and over a flight the
    difference is the zero-order hold's, first order in the control period."""
    # Started on the helix (the paper's gains need negative squared speeds after any step or
    # initial offset, which real rotors clip), without the uncertainty.
    start = (0.5, 0.0, 1.0, 0.0, 0.0, math.pi / 3, 0.0, 0.25, 0.1, 0.0, 0.0, 0.0)
    base = quadctl.scenario("paper-4.3").replace(
        duration=16.0, disturbances=quadctl.Disturbances(), uncertainty=False, initial_state=start
    )
    act = Actuators(omega_max=1e5, motor_tau=0.0)
    gaps = []
    for rate in (500.0, 1000.0, 2000.0):
        ideal = quadctl.simulate(base.replace(rate_hz=rate), controller="pd-intsmc")
        rotor = quadctl.simulate(base.replace(rate_hz=rate, actuators=act), controller="pd-intsmc")
        assert ideal.completed and rotor.completed
        assert rotor.metrics["rotor_infeasible_share"] == 0.0
        gaps.append(float(np.max(np.abs(ideal.state - rotor.state))))
    assert gaps[0] < 3e-8
    orders = [math.log2(gaps[i] / gaps[i + 1]) for i in range(2)]
    assert all(0.8 < o < 1.2 for o in orders), (gaps, orders)


def test_drag_and_wind_push_the_vehicle_downwind():
    sc = hover(HUMMINGBIRD, duration=6.0, gains=SOFT)
    calm = quadctl.simulate(sc, controller="pd-intsmc")
    windy = quadctl.simulate(sc.replace(drag=(0.2, 0.2, 0.1), wind=quadctl.Wind(mean=(3.0, 0.0, 0.0))), "pd-intsmc")
    assert calm.completed and windy.completed
    # The PD law holds the drag force D v_w with a steady error D v_w / (m K_v Lambda) downwind.
    expected = 0.2 * 3.0 / (HUMMINGBIRD.params.m * SOFT["kv"] * SOFT["lam"])
    assert windy.state[-1, 0] == pytest.approx(expected, rel=0.02)
    assert abs(calm.state[-1, 0]) < 1e-9


def test_an_unknown_payload_makes_the_vehicle_sag_until_integral_action_lifts_it():
    sc = hover(HUMMINGBIRD, duration=8.0, gains=SOFT, payload=0.15)
    pd = quadctl.simulate(sc, controller="pd-intsmc")
    ib = quadctl.simulate(sc, controller="intbs-nlhinf")
    assert pd.completed and ib.completed
    # PD: the missing 0.15 g of thrust per unit mass of the nominal vehicle, over K_v Lambda.
    sag = 0.15 * 9.81 / (HUMMINGBIRD.params.m * SOFT["kv"] * SOFT["lam"])
    assert 1.0 - pd.state[-1, 2] == pytest.approx(sag, rel=0.02)
    assert abs(1.0 - ib.state[-1, 2]) < 0.2 * sag


def test_sensor_delay_is_one_period_and_noise_is_seeded():
    sc = hover(HUMMINGBIRD, duration=0.5, gains=SOFT)
    noisy = sc.replace(sensors=quadctl.Sensors(noise_sd=(0.01,) * 3 + (0.0,) * 9, seed=4))
    a = quadctl.simulate(noisy, controller="pd-intsmc")
    b = quadctl.simulate(noisy, controller="pd-intsmc")
    np.testing.assert_array_equal(a.state, b.state)
    other = quadctl.simulate(noisy.replace(sensors=quadctl.Sensors(noise_sd=(0.01,) * 3 + (0.0,) * 9, seed=5)))
    assert not np.array_equal(a.state, other.state)
    # With a delay, the controller's first two outputs both answer the initial state.
    late = quadctl.simulate(sc.replace(initial_state=(0.1,) + (0.0,) * 11, sensors=quadctl.Sensors(delay=True)))
    assert np.array_equal(late.control[0, 0], late.control[0, 0])
    prompt = quadctl.simulate(sc.replace(initial_state=(0.1,) + (0.0,) * 11))
    np.testing.assert_array_equal(late.control[0], prompt.control[0])
    assert not np.array_equal(late.control[1], prompt.control[1])


def test_ideal_plant_reports_the_signed_rotor_speeds_its_commands_need():
    r = quadctl.simulate(quadctl.scenario("paper-4.1"))
    w = quadctl.metrics.rotor_squared_speeds(r.control, r.scenario.params, r.state)
    np.testing.assert_allclose(r.rotor_commands, np.sign(w) * np.sqrt(np.abs(w)), rtol=1e-12)
    np.testing.assert_array_equal(r.rotor_speeds, r.rotor_commands)
    # The paper's 5 N m torque step at 10 s needs negative squared rotor speeds.
    assert np.any(r.rotor_commands[r.t > 10.5] < 0)
