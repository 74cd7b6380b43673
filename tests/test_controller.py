"""``quadctl.Controller``: the core's controller driven from a user's own loop."""

from __future__ import annotations

import sys
import warnings
import weakref

import numpy as np
import pytest

import quadctl

SHORT = quadctl.scenario("paper-4.1").replace(duration=1.0, disturbances=quadctl.Disturbances())


@pytest.mark.parametrize("name", quadctl.CONTROLLERS)
def test_controller_reproduces_the_closed_loop(name):
    """Fed the states of a recorded flight, the controller gives that flight's controls."""
    flight = quadctl.simulate(SHORT, controller=name)
    c = quadctl.Controller(name, params=SHORT.params, gains=SHORT.gains, rate_hz=SHORT.rate_hz)
    out = np.array([c.update(t, s, sp) for t, s, sp in zip(flight.t, flight.state, flight.setpoints, strict=True)])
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


class _Tagged(np.ndarray):
    """An ndarray subclass: not the exact type the update's fast input path reads."""


def test_every_kind_of_input_array_gives_the_same_bits():
    """Exact contiguous float64, strided views, a subclass, a byte-swapped dtype and lists all
    give bit-identical outputs and output arrays of their own; a wrong length is refused."""
    flight = quadctl.simulate(SHORT)
    rows = list(zip(flight.t[:200], flight.state[:200], flight.setpoints[:200], strict=True))

    def variants(v):
        wide = np.zeros((2, 12))
        wide[0] = v
        strided = np.zeros(24)
        strided[::2] = v
        return [
            np.ascontiguousarray(v),
            wide[0],
            strided[::2],
            np.asarray(v).view(_Tagged),
            np.asarray(v, dtype=">f8"),
            list(v),
        ]

    outputs = []
    for i in range(6):
        c = quadctl.Controller("rbfnn-intsmc", params=SHORT.params, gains=SHORT.gains, rate_hz=SHORT.rate_hz)
        outputs.append([c.update(t, variants(s)[i], variants(sp)[i]) for t, s, sp in rows])
    for out in outputs[1:]:
        np.testing.assert_array_equal(np.array(out), np.array(outputs[0]))
    np.testing.assert_array_equal(np.array(outputs[0]), flight.control[:200])
    first = outputs[0]
    assert all(u.dtype == np.float64 and u.shape == (4,) and u.flags.c_contiguous for u in first)
    assert first[0] is not first[1] and not np.shares_memory(first[0], first[1])
    c = quadctl.Controller("rbfnn-intsmc")
    with pytest.raises(quadctl.ParameterError, match="state must have 12 values, got 11"):
        c.update(0.0, np.zeros(11), rows[0][2])
    with pytest.raises(quadctl.ParameterError, match="setpoint must have 12 values, got 13"):
        c.update(0.0, rows[0][1], np.zeros(13))


def test_out_receives_the_output_in_place():
    """``out=`` gets the bits a new array would (exact arrays, strided views, subclasses),
    is returned itself, and a wrong ``out`` is refused before the update runs."""
    flight = quadctl.simulate(SHORT)
    rows = list(zip(flight.t[:300], flight.state[:300], flight.setpoints[:300], strict=True))
    wide = np.zeros(8)
    targets = [np.zeros(4), wide[::2], np.zeros(4).view(_Tagged), np.zeros(4, dtype=">f8")]
    for out in targets:
        c = quadctl.Controller("rbfnn-intsmc", params=SHORT.params, gains=SHORT.gains, rate_hz=SHORT.rate_hz)
        for k, (t, s, sp) in enumerate(rows):
            got = c.update(t, s, sp, out=out)
            assert got is out
            np.testing.assert_array_equal(out, flight.control[k])
    assert np.all(wide[1::2] == 0.0), "a strided out is written only where it views"

    # A subclass whose own assignment raises is written by numpy's copy, not through it (an
    # assignment would fail after the update had been applied).
    class NoAssignment(np.ndarray):
        def __setitem__(self, key, value):
            raise RuntimeError("no assignment")

    c, twin = quadctl.Controller(), quadctl.Controller()
    out = np.zeros(4).view(NoAssignment)
    for t, s, sp in rows[:50]:
        assert c.update(t, s, sp, out=out) is out
        np.testing.assert_array_equal(np.asarray(out), twin.update(t, s, sp))

    c, twin = quadctl.Controller(), quadctl.Controller()
    t, s, sp = rows[0]
    read_only = np.zeros(4)
    read_only.flags.writeable = False
    for bad, named in [
        (np.zeros(5), r"float64 numpy array of 4 values, got a ndarray of float64 \(5,\)$"),
        (np.zeros(4, dtype=np.float32), "got a ndarray of float32"),
        (np.zeros((2, 2)), r"\(2, 2\)"),
        (read_only, "got a read-only ndarray"),
        ([0.0] * 4, "got list$"),
    ]:
        refused = r"Controller.update\(out=...\) must be a writeable .*" + named
        with pytest.raises(quadctl.ParameterError, match=refused):
            c.update(t, s, sp, out=bad)
    # Refused before the update ran: the controller is where its twin is.
    np.testing.assert_array_equal(c.update(t, s, sp), twin.update(t, s, sp))
    # A refused update leaves out as it was.
    out = np.full(4, 7.0)
    bad_state = np.array(s)
    bad_state[0] = np.nan
    with pytest.raises(quadctl.ParameterError, match="state\\[0\\]"):
        c.update(rows[1][0], bad_state, rows[1][2], out=out)
    np.testing.assert_array_equal(out, np.full(4, 7.0))


def _resized(u):
    u.resize((8,), refcheck=False)


def _read_only(u):
    u.flags.writeable = False


def _int64(u):
    # Setting ``dtype`` in place is deprecated from numpy 2.5 on; where it is gone, there is no
    # such change left to guard against.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            u.dtype = np.int64
        except (AttributeError, TypeError):
            pytest.skip("this numpy cannot change an array's dtype in place")


# Ways of keeping a result (each keeps it referenced, or weakly referenced), and of reading
# its last three values back ...
HOLDERS = {
    "a variable": (lambda u: u, lambda h: h[1:]),
    "a list": (lambda u: [u], lambda h: h[0][1:]),
    "a view": (lambda u: u[1:], lambda h: h),
    "a memoryview": (memoryview, lambda h: np.asarray(h)[1:]),
    "a weak reference": (weakref.ref, lambda h: h()[1:]),
    "a numpy object array": (lambda u: np.array([u, None], dtype=object), lambda h: h[0][1:]),
}
# ... and of changing one before dropping it.
CHANGES = {"resized": _resized, "made read-only": _read_only, "viewed as int64": _int64}


@pytest.mark.parametrize("hold, read", HOLDERS.values(), ids=HOLDERS.keys())
def test_a_result_still_held_is_never_written_again(hold, read):
    """``update`` writes a new result into an array it returned before only when nothing else
    references it: a result kept in any way keeps its values through later updates."""
    flight = quadctl.simulate(SHORT)
    rows = list(zip(flight.t[:100], flight.state[:100], flight.setpoints[:100], strict=True))
    c = quadctl.Controller("rbfnn-intsmc", params=SHORT.params, gains=SHORT.gains, rate_hz=SHORT.rate_hz)
    kept = []
    for t, s, sp in rows:
        u = c.update(t, s, sp)
        kept.append(hold(u))
        del u
    checked = 0
    for k, held in enumerate(kept):
        # A weakly referenced result lives on while it is one of the two the controller keeps.
        if not (isinstance(held, weakref.ref) and held() is None):
            np.testing.assert_array_equal(read(held), flight.control[k][1:])
            checked += 1
    assert checked >= 2


@pytest.mark.parametrize("change", CHANGES.values(), ids=CHANGES.keys())
def test_a_result_changed_and_dropped_is_not_handed_out_again(change):
    """An array changed by its caller before being dropped is never written again: every
    result is a float64 array of 4, writeable and contiguous, with the bits ``out=`` gets."""
    flight = quadctl.simulate(SHORT)
    rows = list(zip(flight.t[:60], flight.state[:60], flight.setpoints[:60], strict=True))
    c = quadctl.Controller("rbfnn-intsmc", params=SHORT.params, gains=SHORT.gains, rate_hz=SHORT.rate_hz)
    for k, (t, s, sp) in enumerate(rows):
        u = c.update(t, s, sp)
        assert u.dtype == np.float64 and u.shape == (4,) and u.strides == (8,)
        assert u.flags.writeable and u.flags.c_contiguous and u.flags.owndata
        np.testing.assert_array_equal(u, flight.control[k])
        if k % 3 == 0:
            change(u)
        del u


@pytest.mark.skipif(sys.implementation.name != "cpython", reason="recycling reads CPython's reference counts")
def test_a_dropped_result_is_handed_out_again():
    """The recycling is there: a result dropped before the next update is the array that
    update returns, and ``u = c.update(...)`` alternates between two. Arrays of the same size
    are made in between and kept, so that a new result could not land where a freed one was
    (the allocator hands a freed block to the next object of its size)."""
    c = quadctl.Controller("rbfnn-intsmc")
    s = np.array(SHORT.initial_state)
    r = quadctl.sample_reference(SHORT.trajectory, 0.0)
    blockers = []
    u = c.update(0.0, s, r)
    first = id(u)
    del u
    blockers += [np.empty(4) for _ in range(4)]
    assert id(c.update(1e-3, s, r)) == first
    ids = set()
    for k in range(2, 20):
        u = c.update(k * 1e-3, s, r)
        ids.add(id(u))
        blockers += [np.empty(4) for _ in range(4)]
    assert len(ids) == 2


def test_sample_reference_matches_the_reference_implementation():
    from quadctl.reference import sample_trajectory

    for name in ("paper-4.1", "paper-4.2", "paper-4.3"):
        tr = quadctl.scenario(name).trajectory
        t = np.linspace(0.0, 50.0, 301)
        rust = quadctl.sample_reference(tr, t)
        ref = np.array([sample_trajectory(tr, ti) for ti in t])
        assert rust.shape == (301, 12)
        np.testing.assert_allclose(rust, ref, rtol=0, atol=1e-13)


def _corrupted(k: int, t: float, state: np.ndarray, sp: np.ndarray):
    """About 1 % of the periods (a fixed pseudo-random choice) get one NaN or infinite input;
    returns the inputs and the component the error must name, or None for a good sample."""
    h = (k * 0x9E3779B97F4A7C15 % 2**64) >> 40
    if h % 100 != 7:
        return t, state, sp, None
    bad = (np.nan, np.inf, -np.inf)[h % 3]
    state, sp = state.copy(), sp.copy()
    i = int((h // 12) % 12)
    where = (h // 3) % 3
    if where == 0:
        state[i] = bad
        return t, state, sp, rf"state\[{i}\] \({quadctl.model.labels.STATE_LABELS[i]}\) is {bad!r}"
    if where == 1:
        sp[i] = bad
        return t, state, sp, rf"setpoint\[{i}\] \({quadctl.model.labels.SETPOINT_LABELS[i]}\) is {bad!r}"
    return bad, state, sp, rf"t is {bad!r}"


@pytest.mark.parametrize("name", quadctl.CONTROLLERS)
def test_bad_samples_leave_no_trace(name):
    """1 % non-finite samples in 10,000 updates: each raises a ValueError naming its component,
    and on the good samples the outputs equal, bit for bit, those of a controller that never
    saw the bad ones."""
    flight = quadctl.simulate(SHORT.replace(duration=10.0), controller=name)
    guarded, clean = quadctl.Controller(name), quadctl.Controller(name)
    refused = 0
    for k, (t, state, sp) in enumerate(zip(flight.t[:10_000], flight.state, flight.setpoints, strict=False)):
        t_in, s_in, sp_in, named = _corrupted(k, t, state, sp)
        if named is not None:
            with pytest.raises(ValueError, match=named + "; the controller is unchanged"):
                guarded.update(t_in, s_in, sp_in)
            refused += 1
            continue
        u = guarded.update(t, state, sp)
        assert np.array_equal(u, clean.update(t, state, sp)), k
    assert 80 <= refused <= 120
    assert guarded.diagnostics()["w_norm"] == clean.diagnostics()["w_norm"]


def test_an_update_that_would_overflow_is_refused_and_undone():
    c, twin = quadctl.Controller(), quadctl.Controller()
    sp = quadctl.setpoint(SHORT, 0.0)
    s = np.array(SHORT.initial_state)
    for c_ in (c, twin):
        c_.update(0.0, s, sp)
    huge = s.copy()
    huge[3], huge[9] = 1e308, -1e308
    with pytest.raises(quadctl.ParameterError, match="would .* non-finite"):
        c.update(1e-3, huge, sp)
    np.testing.assert_array_equal(c.update(1e-3, s, sp), twin.update(1e-3, s, sp))


def test_reference_is_the_deprecated_name_of_setpoint():
    sp = quadctl.setpoint(SHORT, 0.0)
    s = np.array(SHORT.initial_state)
    new = quadctl.Controller().update(0.0, s, setpoint=sp)
    with pytest.warns(DeprecationWarning, match="now called setpoint"):
        old = quadctl.Controller().update(0.0, s, reference=sp)
    np.testing.assert_array_equal(old, new)
    with pytest.raises(TypeError, match="both setpoint and reference"):
        quadctl.Controller().update(0.0, s, sp, reference=sp)
    with pytest.raises(TypeError, match="missing required argument: 'setpoint'"):
        quadctl.Controller().update(0.0, s)


def test_setpoints_from_a_trajectory_a_scenario_and_a_result():
    r = quadctl.simulate(SHORT, record=10)
    t = r.t[7]
    expected = quadctl.sample_reference(SHORT.trajectory, t)
    for got in (quadctl.setpoint(SHORT, t), quadctl.setpoint(SHORT.trajectory, t), quadctl.setpoint(r, t)):
        np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(r.setpoint(7), expected)
    assert r.setpoints.shape == (len(r.t), 12)
    np.testing.assert_array_equal(r.setpoints[7], expected)
    # Not the same vector as a row of SimResult.reference: velocity sits where the attitude is.
    np.testing.assert_array_equal(r.setpoint(7)[3:6], r.reference[7, 6:9])
