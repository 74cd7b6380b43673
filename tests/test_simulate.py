"""The Python API of a flight: shapes, fields, recording modes, and the same fields from both backends."""

from __future__ import annotations

import numpy as np
import pytest

import quadctl


def _same(a, b) -> bool:
    """Equality of metric dicts, with NaN equal to NaN."""
    return repr(a) == repr(b)


SHORT = quadctl.scenario("paper-4.1").replace(duration=2.0, disturbances=quadctl.Disturbances())


@pytest.mark.parametrize("backend", quadctl.BACKENDS)
@pytest.mark.parametrize("controller", quadctl.CONTROLLERS)
def test_result_fields_and_shapes(backend, controller):
    r = quadctl.simulate(SHORT, controller=controller, backend=backend)
    n = SHORT.steps + 1
    assert (r.controller, r.backend, r.status, r.t_end) == (controller, backend, "completed", 2.0)
    assert r.t.shape == (n,) and r.t[1] == pytest.approx(1e-3)
    assert r.state.shape == (n, 12) and r.reference.shape == (n, 12) and r.control.shape == (n, 4)
    shapes = {k: v.shape for k, v in r.diagnostics.items()}
    assert shapes == {
        "f_hat": (n, 3),
        "w_norm": (n,),
        "attitude_command": (n, 2),
        "eta_r_dd": (n, 3),
        "flags": (n,),
        "noise": (n, 6),
    }
    np.testing.assert_array_equal(r.state[0], SHORT.initial_state)
    assert np.isfinite(r.state).all() and np.isfinite(r.control).all()
    # The reference's position part is the trajectory; its attitude part the filtered command.
    np.testing.assert_allclose(r.reference[0, :3], [0.5, 0.0, 1.0], atol=1e-15)
    assert r.reference[0, 3] == pytest.approx(r.diagnostics["attitude_command"][0, 0])
    assert r.error.shape == (n, 12)
    for key in ("pos_rms", "pos_max", "att_rms", "final_pos_error", "pos_rms_total", "recovery"):
        assert key in r.metrics
    assert len(r.metrics["pos_rms"]) == 3


def test_network_is_off_in_the_baseline():
    pd = quadctl.simulate(SHORT, controller="pd-intsmc")
    nn = quadctl.simulate(SHORT, controller="rbfnn-intsmc")
    assert np.all(pd.diagnostics["w_norm"] == 0.0) and np.all(pd.diagnostics["f_hat"] == 0.0)
    assert nn.diagnostics["w_norm"][-1] > 0.0


def test_decimated_recording_keeps_every_kth_sample_and_full_rate_metrics():
    full = quadctl.simulate(SHORT)
    dec = quadctl.simulate(SHORT, record=10)
    assert dec.t.shape == (SHORT.steps // 10 + 1,)
    np.testing.assert_array_equal(dec.state, full.state[::10])
    np.testing.assert_array_equal(dec.control, full.control[::10])
    assert _same(dec.metrics, full.metrics)


def test_same_inputs_give_bit_identical_results():
    a = quadctl.simulate(quadctl.scenario("paper-4.2").replace(duration=3.0, disturbances=quadctl.Disturbances()))
    b = quadctl.simulate(quadctl.scenario("paper-4.2").replace(duration=3.0, disturbances=quadctl.Disturbances()))
    assert a.state.tobytes() == b.state.tobytes() and a.control.tobytes() == b.control.tobytes()


def test_substeps_converge_to_the_same_flight():
    one = quadctl.simulate(SHORT)
    four = quadctl.simulate(SHORT.replace(substeps=4))
    # Same controller samples; RK4 with h = 1 ms is already accurate to far below a millimetre.
    assert np.abs(one.state[:, :3] - four.state[:, :3]).max() < 1e-6


def test_rate_changes_the_discretisation_not_the_behaviour():
    fast = quadctl.simulate(SHORT)
    slow = quadctl.simulate(SHORT.replace(rate_hz=500.0))
    assert slow.t.shape == (1001,)
    # dt explicit in every update: at half the rate the trajectory stays within a few mm.
    assert np.abs(fast.state[::2, :3] - slow.state[:, :3]).max() < 5e-3


def test_dynamics_api_shapes():
    eta, rate = np.array([0.1, 0.2, 0.3]), np.array([0.5, -0.2, 0.1])
    assert quadctl.dynamics.mass_matrix(eta).shape == (3, 3)
    assert quadctl.dynamics.coriolis_matrix(eta, rate).shape == (3, 3)
    d = quadctl.dynamics.state_derivative(0.0, np.zeros(12), 0.74 * 9.81, [0, 0, 0])
    assert d.shape == (12,) and np.abs(d).max() < 1e-15
    d = quadctl.dynamics.state_derivative(0.0, np.zeros(12), 0.74 * 9.81, [0, 0, 0], force=(5, 0, 0))
    assert d[6] == pytest.approx(-5 / 0.74)
    w = quadctl.dynamics.rotor_unmix([0.74 * 9.81, 0, 0, 0])
    np.testing.assert_allclose(quadctl.dynamics.rotor_mix(w), [0.74 * 9.81, 0, 0, 0], atol=1e-12)


def test_scenario_replace_accepts_partial_params_and_gains():
    s = SHORT.replace(params={"m": 0.9}, gains={"kv": 10.0})
    assert s.params.m == 0.9 and s.params.ixx == 0.004 and s.gains.kv == 10.0 and s.gains.lam == 3.0


def test_python_and_rust_defaults_are_the_same():
    """The defaults live on both sides of the boundary (Rust users get them too); they must not drift."""
    from quadctl.model.config import gains_config, params_config

    assert quadctl._core.default_params() == params_config(quadctl.QuadParams())
    assert quadctl._core.default_gains() == gains_config(quadctl.Gains())
    assert quadctl._core.controller_names() == list(quadctl.CONTROLLERS)


@pytest.mark.parametrize("backend", quadctl.BACKENDS)
def test_both_backends_count_the_steps_alike(backend):
    """``duration * rate_hz = 2.5`` rounds half away from zero, as the core does: 3 periods."""
    s = SHORT.replace(duration=0.0025)
    assert s.steps == 3
    assert len(quadctl.simulate(s, backend=backend).t) == 4
    from quadctl.model.scenario import control_periods

    assert [control_periods(d, 1000.0) for d in (0.0005, 0.0015, 0.0025, 0.00249999)] == [1, 2, 3, 2]


@pytest.mark.parametrize("backend", quadctl.BACKENDS)
def test_a_non_finite_reference_ends_the_flight_as_faulted(backend):
    """A valid trajectory whose acceleration overflows (omega^2 a = -inf): the controller's
    input guard ends the flight before the first update."""
    traj = quadctl.Harmonic(omega=1e200, x=quadctl.Axis(a=0.5), z=quadctl.Axis(offset=1.0))
    r = quadctl.simulate(SHORT.replace(trajectory=traj), backend=backend)
    assert (r.status, len(r.t), r.t_end) == ("faulted", 0, 0.0)
    assert "non-finite at t = 0 s" in r.message and "reference[6]" in r.message


@pytest.mark.parametrize("name", ["paper-4.1", "crazyflie-helix"])
@pytest.mark.parametrize("record", ["full", 7])
def test_a_single_flight_records_what_a_batch_records_bit_for_bit(name, record):
    """`simulate` writes its samples straight into the memory its arrays view (one allocation
    for all fields); `batch.simulate` keeps them in the core's own vectors. Same bits, same
    shapes and dtypes, and the arrays are ordinary C-contiguous writeable arrays."""
    s = quadctl.scenario(name)
    one = quadctl.simulate(s, record=record)
    (other,) = quadctl.batch.simulate([s], workers=1, record=record).results
    fields = ("t", "state", "reference", "control", "rotor_commands", "rotor_speeds")
    pairs = [(f, getattr(one, f), getattr(other, f)) for f in fields]
    pairs += [(f, one.diagnostics[f], other.diagnostics[f]) for f in one.diagnostics]
    for field, a, b in pairs:
        assert a.shape == b.shape and a.dtype == b.dtype, field
        assert a.tobytes() == b.tobytes(), field
        assert a.flags.c_contiguous and a.flags.writeable, field
    assert repr(one.metrics) == repr(other.metrics)  # NaN where no sample counts


def test_reused_and_fresh_recording_memory_hold_the_same_bits():
    """A recording into memory an earlier one left (written with non-temporal stores) and one
    into fresh memory (ordinary stores, while the earlier result is alive) hold the same bits."""
    s = quadctl.scenario("paper-4.1").replace(duration=31.0)
    first = quadctl.simulate(s)
    fresh = quadctl.simulate(s)  # `first` still holds its memory
    fields = ("t", "state", "reference", "control", "rotor_commands", "rotor_speeds")

    def arrays(r):
        return [getattr(r, f) for f in fields] + [r.diagnostics[f] for f in r.diagnostics]

    kept = [a.copy() for a in arrays(first)]
    del first
    assert quadctl._core.spare_recording_bytes() > 0
    reused = quadctl.simulate(s)
    assert quadctl._core.spare_recording_bytes() == 0  # it took the spare
    for r in (fresh, reused):
        assert [a.tobytes() for a in arrays(r)] == [a.tobytes() for a in kept]


def test_the_noise_column_is_recorded_with_noise_and_zeros_without():
    """The noise column holds the flight's disturbance noise (zeros without noise), the
    batch's bit for bit, in an ordinary writeable array."""
    quiet = quadctl.scenario("paper-4.1")
    noisy = quiet.replace(noise=quadctl.Noise(sd=(1.0, 0.5, 0.0, 0.1, 0.1, 0.02), seed=7))
    for s, any_noise in [(quiet, False), (noisy, True)]:
        one = quadctl.simulate(s)
        (other,) = quadctl.batch.simulate([s], workers=1, record="full").results
        a, b = one.diagnostics["noise"], other.diagnostics["noise"]
        assert one.status == "completed", one.message
        assert a.shape == b.shape == (s.steps + 1, 6) and a.dtype == np.float64
        assert a.tobytes() == b.tobytes()
        assert bool(a.any()) == any_noise
        assert a.flags.c_contiguous and a.flags.writeable
        assert one.state.tobytes() == other.state.tobytes()


def test_a_noise_free_flight_in_memory_a_noisy_one_left_shows_zero_noise():
    """The noise column of a noise-free flight is zeroed before the flight, also in the
    memory of a dropped recording whose column held noise."""
    quiet = quadctl.scenario("paper-4.1")
    noisy = quiet.replace(noise=quadctl.Noise(sd=(1.0, 0.5, 0.0, 0.1, 0.1, 0.02), seed=7))
    r = quadctl.simulate(noisy)
    assert r.diagnostics["noise"].any()
    del r
    assert quadctl._core.spare_recording_bytes() > 0
    r = quadctl.simulate(quiet)
    assert quadctl._core.spare_recording_bytes() == 0  # it took the noisy flight's memory
    assert not r.diagnostics["noise"].any()
    (b,) = quadctl.batch.simulate([quiet], workers=1, record="full").results
    assert r.state.tobytes() == b.state.tobytes()


def test_a_diverged_flight_keeps_the_rows_it_flew():
    """A flight that stops early shows only the samples it recorded, in arrays of that length."""
    s = quadctl.scenario("paper-4.1").replace(gains={"adapt": 1e5})
    r = quadctl.simulate(s)
    (b,) = quadctl.batch.simulate([s], workers=1, record="full").results
    assert r.status == b.status != "completed"
    assert len(r.t) == len(b.t) < s.steps + 1
    assert r.state.shape == (len(r.t), 12) and r.state.tobytes() == b.state.tobytes()
