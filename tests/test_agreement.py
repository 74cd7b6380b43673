"""The Rust core against the pure-Python reference: the same model, integrator, controllers
and closed loop, written independently from docs/algorithm.md, must agree to within 1e-8
(m, rad) at every sample of the paper's flights."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import quadctl
from quadctl import dynamics as rust_dyn
from quadctl import reference

TOLERANCE = 1e-8
"""m and rad; the observed differences are ~1e-14 (rounding), so 1e-8 leaves room for
compilers and platforms while catching any modelling difference, which shows up at 1e-4 or more."""


def _assert_agree(rust: quadctl.SimResult, ref: quadctl.SimResult) -> None:
    """Every sample of two flights of one scenario agrees (same status, length and times)."""
    assert rust.status == ref.status and rust.t_end == ref.t_end
    np.testing.assert_array_equal(rust.t, ref.t)
    pose = np.abs(rust.state[:, :6] - ref.state[:, :6]).max()
    assert pose < TOLERANCE, f"position/attitude differ by {pose:.3e}"
    rates = np.abs(rust.state[:, 6:] - ref.state[:, 6:]).max()
    assert rates < 1e3 * TOLERANCE
    assert np.abs(rust.reference[:, :6] - ref.reference[:, :6]).max() < TOLERANCE
    # Controls are forces of order 10 N and torques of order 10 N m.
    assert np.abs(rust.control - ref.control).max() < 1e3 * TOLERANCE
    assert np.abs(rust.diagnostics["w_norm"] - ref.diagnostics["w_norm"]).max() < 1e3 * TOLERANCE
    np.testing.assert_array_equal(rust.diagnostics["flags"], ref.diagnostics["flags"])


@pytest.mark.parametrize(
    ("scenario", "controller"),
    [
        ("paper-4.1", "rbfnn-intsmc"),
        ("paper-4.1", "pd-intsmc"),
        ("paper-4.3", "rbfnn-intsmc"),
        ("paper-4.3", "bs-nlhinf"),
        ("paper-4.3", "intbs-nlhinf"),
        ("paper-4.2", "rbfnn-intsmc"),
    ],
)
def test_rust_matches_reference_at_every_sample(fly, scenario, controller):
    rust = fly(scenario, controller, "rust")
    ref = fly(scenario, controller, "reference")
    assert rust.status == ref.status == "completed"
    assert rust.t.shape == ref.t.shape == (quadctl.scenario(scenario).steps + 1,)
    _assert_agree(rust, ref)


_X_STEP = quadctl.Disturbances(magnitude=(5.0, 0, 0, 0, 0, 0), onset=(5.0, 0, 0, 0, 0, 0))
"""The first step of the paper's examples alone: 5 N on x from 5 s."""

SE3_FLIGHTS = {
    # The whole circle with the uncertainty Delta, which SE3 (no integral action) does not
    # reject: 0.26 m RMS.
    "paper-4.1-undisturbed": (quadctl.scenario("paper-4.1").replace(disturbances=quadctl.Disturbances()), 40.0),
    # The helix up to the first torque step, with the 5 N step on x at 5 s.
    "paper-4.3-to-9.5s": (quadctl.scenario("paper-4.3").replace(duration=9.5, disturbances=_X_STEP), 9.5),
    # Example 4.2's noise (1 N, 1 N m per period) on the line stretches, up to the first torque step.
    "paper-4.2-to-9.5s": (quadctl.scenario("paper-4.2").replace(duration=9.5, disturbances=_X_STEP), 9.5),
    # As shipped: SE3 cannot hold the 5 N m roll step of 10 s (D / (Ixx kR) = 2.3 > 1, no
    # equilibrium; docs/controllers.md) and leaves the envelope at 10.11 s. Both stop there.
    "paper-4.1": (quadctl.scenario("paper-4.1"), 10.109),
}


@pytest.mark.parametrize("name", list(SE3_FLIGHTS))
def test_se3_matches_reference_at_every_sample(name):
    """Measured: the two backends differ by at most 4e-16 m / rad in pose, 4e-14 in the controls."""
    scenario, t_end = SE3_FLIGHTS[name]
    rust = quadctl.simulate(scenario, "se3")
    ref = quadctl.simulate(scenario, "se3", backend="reference")
    assert rust.t_end == pytest.approx(t_end, abs=1e-9)
    assert rust.status == ("diverged" if t_end < scenario.duration else "completed")
    _assert_agree(rust, ref)


def test_noise_generator_is_the_same_sequence():
    rust = quadctl._core.noise_block(42, 2000)
    ref = reference.noise_block(42, 2000)
    assert rust.shape == ref.shape == (2000, 6)
    assert np.abs(rust - ref).max() < 1e-14


def test_noise_applied_in_example_4_2_matches(fly):
    rust = fly("paper-4.2", "rbfnn-intsmc", "rust").diagnostics["noise"]
    ref = fly("paper-4.2", "rbfnn-intsmc", "reference").diagnostics["noise"]
    assert np.abs(rust - ref).max() < 1e-14
    assert rust[:-1].std() == pytest.approx(1.0, abs=0.02)


def _random_states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1.0, 1.0, size=(n, 12))
    s[:, 3:5] *= 1.3
    s[:, 9:] *= 5.0
    return s


@pytest.mark.parametrize("i", range(20))
def test_model_functions_agree(i):
    p = quadctl.QuadParams(iyy=0.0052)
    s = _random_states(20, 7)[i]
    eta, eta_d = s[3:6], s[9:12]
    np.testing.assert_allclose(rust_dyn.mass_matrix(eta, p), reference.mass_matrix(eta, p), rtol=0, atol=1e-17)
    np.testing.assert_allclose(
        rust_dyn.coriolis_matrix(eta, eta_d, p), reference.coriolis_matrix(eta, eta_d, p), rtol=0, atol=1e-16
    )
    tau = np.array([0.01, -0.02, 0.005])
    force, torque = (0.5, -1.0, 2.0), (0.1, 0.0, -0.2)
    a = rust_dyn.state_derivative(0.3, s, 8.0, tau, p, force=force, torque=torque)
    b = reference.state_derivative(0.3, s, 8.0, tau, p, force=force, torque=torque)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    u = np.array([7.3, 0.02, -0.01, 0.003])
    np.testing.assert_allclose(rust_dyn.rotor_unmix(u, p), reference.inverse_mixer(u, p), rtol=1e-13)


def _flat(metrics: dict) -> dict[str, float]:
    from quadctl.studies.batch import metrics_row

    return metrics_row(metrics)


@pytest.mark.parametrize(
    ("scenario", "controller"),
    [
        ("paper-4.1", "rbfnn-intsmc"),
        ("paper-4.1", "pd-intsmc"),
        ("paper-4.2", "rbfnn-intsmc"),
        ("paper-4.3", "bs-nlhinf"),
    ],
)
def test_streaming_metrics_match_the_numpy_definitions(fly, scenario, controller):
    """The core computes the metrics while it flies (so that batches can keep metrics only);
    they must equal quadctl.metrics.compute_metrics over the recorded arrays."""
    from quadctl.analysis.metrics import metrics_of

    r = fly(scenario, controller, "rust")
    streamed, defined = _flat(r.metrics), _flat(metrics_of(r))
    assert streamed.keys() == defined.keys()
    for key, v in defined.items():
        assert streamed[key] == pytest.approx(v, rel=1e-10, abs=1e-14, nan_ok=True), key


def _every_plant_feature(scenario: quadctl.Scenario) -> quadctl.Scenario:
    """``scenario`` on a rotor plant with every option the plant has: x-layout rotors with an
    idle speed and motor lag, an unknown payload, drag, gusty wind, noisy and late sensors."""
    return scenario.replace(
        duration=3.0,
        rate_hz=500.0,
        disturbances=quadctl.Disturbances(),
        actuators=quadctl.Actuators(omega_max=1500.0, omega_min=50.0, motor_tau=0.01, layout="x"),
        payload=0.05,
        drag=(0.1, 0.1, 0.2),
        wind=quadctl.Wind(mean=(1.0, -0.5, 0.0), gust_sd=(0.5, 0.5, 0.2), gust_time=1.0, seed=3),
        sensors=quadctl.Sensors(noise_sd=(0.002,) * 3 + (0.001,) * 3 + (0.01,) * 3 + (0.005,) * 3, seed=5, delay=True),
        # Gains that stay inside these rotors' limits (the paper's torque gains do not).
        gains={
            "rho_n": 0.2,
            "rho_w": 0.5,
            "k_w": 15.0,
            "k_n": 8.0,
            "filter_wn": 30.0,
            "adapt": 5.0,
            "lam": 1.0,
            "kv": 4.0,
        },
    )


@pytest.mark.parametrize("controller", ["rbfnn-intsmc", "pd-intsmc", "intbs-nlhinf"])
@pytest.mark.parametrize("layout", ["x", "+"])
def test_rust_matches_reference_on_the_rotor_plant(controller, layout):
    sc = _every_plant_feature(quadctl.scenario("paper-4.3"))
    sc = sc.replace(actuators=dataclasses.replace(sc.actuators, layout=layout))
    rust = quadctl.simulate(sc, controller=controller)
    ref = quadctl.simulate(sc, controller=controller, backend="reference")
    assert rust.status == ref.status
    assert rust.t.shape == ref.t.shape
    assert np.abs(rust.state[:, :6] - ref.state[:, :6]).max() < TOLERANCE
    # Rotor speeds are of order 1000 rad/s.
    scale = sc.actuators.omega_max
    assert np.abs(rust.rotor_speeds - ref.rotor_speeds).max() < scale * TOLERANCE
    assert np.abs(rust.rotor_commands - ref.rotor_commands).max() < scale * TOLERANCE
    assert np.abs(rust.control - ref.control).max() < 1e3 * TOLERANCE
    streamed, defined = _flat(rust.metrics), _flat(ref.metrics)
    for key, v in defined.items():
        assert streamed[key] == pytest.approx(v, rel=1e-7, abs=1e-9, nan_ok=True), key


@pytest.mark.parametrize("layout", ["x", "+"])
def test_streaming_metrics_match_the_numpy_definitions_on_the_rotor_plant(layout):
    from quadctl.analysis.metrics import metrics_of

    sc = _every_plant_feature(quadctl.scenario("paper-4.3"))
    sc = sc.replace(actuators=dataclasses.replace(sc.actuators, layout=layout))
    r = quadctl.simulate(sc, controller="pd-intsmc")
    assert r.completed and max(r.metrics["rotor_at_min_share"]) > 0
    streamed, defined = _flat(r.metrics), _flat(metrics_of(r))
    assert streamed.keys() == defined.keys()
    for key, v in defined.items():
        assert streamed[key] == pytest.approx(v, rel=1e-10, abs=1e-14, nan_ok=True), key


@pytest.mark.parametrize("controller", ["rbfnn-intsmc", "intbs-nlhinf", "bs-nlhinf"])
def test_rust_matches_reference_with_every_real_vehicle_feature_on(controller):
    """The gain rule's gains (thrust vector, e-modification, origin-free inputs, feed-forward),
    a tight weight bound, and a start far off the reference: the tilt cone, the thrust limits,
    the yaw cut of the allocation, the anti-windup holds and the projection all act."""
    s = quadctl.scenario("crazyflie-payload").replace(
        duration=4.0, initial_state=(2.0, -1.0, 0.3, 0.3, -0.2, 0.5) + (0.0,) * 6
    )
    gains = dataclasses.replace(s.vehicle.gains(controller, s.rate_hz), w_max=0.3, adapt=5.0)
    s = s.replace(gains=gains)
    rust = quadctl.simulate(s, controller=controller)
    ref = quadctl.simulate(s, controller=controller, backend="reference")
    assert rust.status == ref.status == "completed"
    assert np.abs(rust.state[:, :6] - ref.state[:, :6]).max() < TOLERANCE
    assert np.abs(rust.rotor_speeds - ref.rotor_speeds).max() < s.actuators.omega_max * TOLERANCE
    assert np.abs(rust.control - ref.control).max() < 1e3 * TOLERANCE
    flags = rust.diagnostics["flags"]
    np.testing.assert_array_equal(flags, ref.diagnostics["flags"])
    from quadctl.model.labels import FLAG_THRUST_LIMIT, FLAG_YAW_SATURATED

    assert (flags & FLAG_THRUST_LIMIT).any() and (flags & FLAG_YAW_SATURATED).any()
    if controller == "rbfnn-intsmc":
        assert rust.diagnostics["w_norm"].max() == pytest.approx(0.3)
