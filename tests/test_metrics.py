"""Flight metrics (docs/metrics.md) on synthetic arrays whose answers are known in closed form."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from quadctl.analysis.metrics import (
    METRIC_KEYS,
    METRIC_UNITS,
    compute_metrics,
    metrics_of,
    metrics_table,
    onsets_of,
    rotor_squared_speeds,
)
from quadctl.errors import ParameterError
from quadctl.flights.result import SimResult
from quadctl.model.params import QuadParams
from quadctl.model.scenario import Disturbances, Harmonic, Scenario

P = QuadParams()
HOVER = P.m * P.g
DOCS = Path(__file__).resolve().parents[1] / "docs" / "metrics.md"


def flight(n: int = 1001, h: float = 0.01):
    """Zero state and reference (no error), hover control: the arrays of a perfect flight."""
    t = np.arange(n) * h
    state = np.zeros((n, 12))
    reference = np.zeros((n, 12))
    control = np.zeros((n, 4))
    control[:, 0] = HOVER
    return t, state, reference, control


def metrics(t, state, reference, control, onsets=None, **kw):
    return compute_metrics(t, state, reference, control, P, onsets, **kw)


# ---------------------------------------------------------------------------------------------
# Tracking error
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("column", "value"),
    [(0, 0.1), (1, -0.2), (2, 0.05), (3, 0.02), (4, -0.01), (5, 0.3)],
)
def test_constant_error_on_one_column(column, value):
    n, h = 1001, 0.01
    t, s, r, u = flight(n, h)
    r[:, column] = value  # e = r - s = value
    m = metrics(t, s, r, u)
    group, other = ("pos", "att") if column < 3 else ("att", "pos")
    i = column % 3
    expected = [0.0, 0.0, 0.0]
    expected[i] = abs(value)
    assert m[f"{group}_rms"] == pytest.approx(expected, abs=1e-12)
    assert m[f"{group}_max"] == pytest.approx(expected, abs=1e-15)
    assert m[f"{group}_rms_total"] == pytest.approx(abs(value), rel=1e-12)
    assert m[f"{group}_max_total"] == pytest.approx(abs(value), rel=1e-15)
    assert m[f"{group}_rms_after_transient"] == pytest.approx(expected, abs=1e-12)
    assert m[f"{group}_max_after_transient_total"] == pytest.approx(abs(value), rel=1e-15)
    # rectangle rule over every sample: n h = duration + h
    iae = [0.0, 0.0, 0.0]
    iae[i] = abs(value) * n * h
    ise = [0.0, 0.0, 0.0]
    ise[i] = value**2 * n * h
    assert m[f"{group}_iae"] == pytest.approx(iae, rel=1e-12, abs=1e-15)
    assert m[f"{group}_ise"] == pytest.approx(ise, rel=1e-12, abs=1e-15)
    duration = t[-1]
    assert m[f"{group}_iae"][i] == pytest.approx(abs(value) * duration, abs=abs(value) * h * 1.0001)
    assert m[f"steady_state_{group}_total"] == pytest.approx(abs(value), rel=1e-12)
    assert m[f"final_{group}_error"] == pytest.approx(abs(value), rel=1e-15)
    for key in ("rms", "max", "iae", "ise"):
        assert m[f"{other}_{key}"] == [0.0, 0.0, 0.0]
    assert m[f"final_{other}_error"] == 0.0


@pytest.mark.parametrize(
    ("amplitude", "freq", "shape"),
    [(0.1, 1.0, np.sin), (0.5, 0.5, np.sin), (0.2, 2.0, np.cos), (1.0, 0.25, np.cos)],
)
def test_sinusoidal_error_rms_is_amplitude_over_sqrt2(amplitude, freq, shape):
    n, h = 8001, 0.001  # 8 s: a whole number of periods for every frequency above
    t, s, r, u = flight(n, h)
    s[:, 1] = -amplitude * shape(2 * math.pi * freq * t)
    m = metrics(t, s, r, u)
    assert m["pos_rms"][1] == pytest.approx(amplitude / math.sqrt(2), rel=1e-3)
    assert m["pos_rms"][0] == 0.0 and m["pos_rms"][2] == 0.0
    assert m["pos_max"][1] == pytest.approx(amplitude, rel=1e-6)
    assert m["pos_ise"][1] == pytest.approx(amplitude**2 / 2 * n * h, rel=1e-3)
    assert m["pos_iae"][1] == pytest.approx(2 / math.pi * amplitude * n * h, rel=1e-3)


def test_norm_totals_combine_the_axes():
    t, s, r, u = flight(101)
    r[:, 0], r[:, 1] = 0.3, 0.4
    m = metrics(t, s, r, u)
    assert m["pos_rms_total"] == pytest.approx(0.5, rel=1e-12)
    assert m["pos_max_total"] == pytest.approx(0.5, rel=1e-15)
    assert m["final_pos_error"] == pytest.approx(0.5, rel=1e-15)


def test_total_rms_squared_is_the_sum_of_axis_rms_squared():
    rng = np.random.default_rng(7)
    t, s, r, u = flight(500)
    s[:, 0:6] = rng.normal(size=(500, 6))
    m = metrics(t, s, r, u)
    for group in ("pos", "att"):
        assert m[f"{group}_rms_total"] ** 2 == pytest.approx(sum(v**2 for v in m[f"{group}_rms"]), rel=1e-12)
        assert m[f"{group}_max_total"] >= max(m[f"{group}_max"])
    e = -s[:, 0:3]
    assert m["pos_max_total"] == pytest.approx(np.max(np.linalg.norm(e, axis=1)), rel=1e-15)


def test_after_transient_excludes_the_early_samples():
    h = 0.125  # binary-exact sample times
    t, s, r, u = flight(81, h)  # 0 .. 10 s
    r[t < 5.0, 2] = 2.0
    r[t >= 5.0, 2] = 0.01
    m = metrics(t, s, r, u, transient=5.0)
    assert m["pos_max_total"] == 2.0
    assert m["pos_rms_after_transient"] == pytest.approx([0.0, 0.0, 0.01], abs=1e-15)
    assert m["pos_max_after_transient_total"] == pytest.approx(0.01, rel=1e-15)
    assert m["pos_max_after_transient"] == pytest.approx([0.0, 0.0, 0.01], abs=1e-15)


def test_transient_longer_than_the_flight_is_undefined():
    t, s, r, u = flight(11)
    m = metrics(t, s, r, u, transient=100.0)
    assert math.isnan(m["pos_rms_after_transient_total"])
    assert all(math.isnan(v) for v in m["att_max_after_transient"])


@pytest.mark.parametrize(("window", "first_index"), [(5.0, 40), (2.5, 60), (0.0, 80), (100.0, 0)])
def test_steady_state_window_includes_its_first_sample(window, first_index):
    h = 0.125
    t, s, r, u = flight(81, h)  # t_end = 10 s
    r[:, 0] = 1.0
    r[first_index:, 0] = 0.01
    r[:, 4] = 0.5
    r[first_index:, 4] = 0.002
    m = metrics(t, s, r, u, final_window=window)
    assert m["steady_state_pos"] == pytest.approx([0.01, 0.0, 0.0], abs=1e-15)
    assert m["steady_state_pos_total"] == pytest.approx(0.01, rel=1e-15)
    assert m["steady_state_att"] == pytest.approx([0.0, 0.002, 0.0], abs=1e-15)
    assert m["steady_state_att_total"] == pytest.approx(0.002, rel=1e-15)


def test_final_errors_are_the_last_sample_norms():
    t, s, r, u = flight(101)
    s[-1, 0:3] = [1.0, 2.0, 2.0]
    s[-1, 3:6] = [0.0, 0.3, 0.4]
    m = metrics(t, s, r, u)
    assert m["final_pos_error"] == pytest.approx(3.0, rel=1e-15)
    assert m["final_att_error"] == pytest.approx(0.5, rel=1e-15)


# ---------------------------------------------------------------------------------------------
# Recovery
# ---------------------------------------------------------------------------------------------

# h = 0.01, onset at sample 100 (t = 1 s); outside the band on the listed index ranges.
RECOVERY_CASES = [
    ("recovers after 0.5 s", [(100, 150)], 0.5),
    ("never back in the band", [(100, 1001)], None),
    ("never leaves the band", [], 0.0),
    ("outside only before the onset", [(50, 100)], 0.0),
    ("out, in, out again, in", [(100, 111), (131, 161)], 0.61),
    ("leaves late, comes back", [(400, 420)], 3.2),
    ("out only at the last sample", [(1000, 1001)], None),
]


@pytest.mark.parametrize(("case", "outside", "expected"), RECOVERY_CASES, ids=[c[0] for c in RECOVERY_CASES])
def test_recovery_time(case, outside, expected):
    t, s, r, u = flight(1001, 0.01)
    for a, b in outside:
        r[a:b, 0] = 0.3
    m = metrics(t, s, r, u, {"x": float(t[100])}, recovery_band=0.05)
    (entry,) = m["recovery"]
    assert entry["channel"] == "x"
    assert entry["onset"] == t[100]
    if expected is None:
        assert entry["recovery_time"] is None
    else:
        assert entry["recovery_time"] == pytest.approx(expected, abs=1e-9)


def test_recovery_band_edge_counts_as_inside():
    t, s, r, u = flight(101, 0.125)
    r[:, 0] = 0.25  # |e| = band exactly: inside
    r[10:20, 0] = 0.5
    m = metrics(t, s, r, u, [("y", 0.0)], recovery_band=0.25)
    assert m["recovery"][0]["recovery_time"] == 20 * 0.125


def test_recovery_uses_the_vector_norm():
    t, s, r, u = flight(101, 0.125)
    r[:, 0] = 0.03
    r[:, 1] = 0.03  # each axis inside 0.04, the norm 0.0424 is not
    r[50:, 0:2] = 0.0
    m = metrics(t, s, r, u, [("z", 0.0)], recovery_band=0.04)
    assert m["recovery"][0]["recovery_time"] == 50 * 0.125


def test_recovery_windows_end_at_the_next_onset():
    t, s, r, u = flight(1001, 0.01)
    r[100:300, 1] = 1.0  # outside from the first onset up to the second
    r[300:350, 1] = 1.0  # and for 0.5 s after the second
    onsets = [("theta", float(t[300])), ("x", float(t[100]))]  # unsorted on purpose
    m = metrics(t, s, r, u, onsets)
    assert [e["channel"] for e in m["recovery"]] == ["x", "theta"]
    assert m["recovery"][0]["recovery_time"] is None
    assert m["recovery"][1]["recovery_time"] == pytest.approx(0.5, abs=1e-9)


def test_equal_onsets_share_a_window():
    t, s, r, u = flight(1001, 0.01)
    r[500:550, 2] = 1.0
    m = metrics(t, s, r, u, [("phi", 5.0), ("z", 5.0), ("x", 8.0)])
    assert [e["channel"] for e in m["recovery"]] == ["phi", "z", "x"]
    assert m["recovery"][0]["recovery_time"] == pytest.approx(0.5, abs=1e-9)
    assert m["recovery"][1]["recovery_time"] == m["recovery"][0]["recovery_time"]
    assert m["recovery"][2]["recovery_time"] == 0.0


def test_onset_after_the_last_sample_is_not_measured():
    t, s, r, u = flight(101, 0.01)
    m = metrics(t, s, r, u, {"psi": 30.0})
    assert math.isnan(m["recovery"][0]["recovery_time"])


@pytest.mark.parametrize(
    ("onsets", "channels"),
    [
        (None, []),
        ([], []),
        ({"y": 0.5, "x": 0.2}, ["x", "y"]),
        ([("z", 0.3)], ["z"]),
        ([0.4, 0.1], [None, None]),
    ],
)
def test_onset_forms(onsets, channels):
    t, s, r, u = flight(101)
    m = metrics(t, s, r, u, onsets)
    assert [e["channel"] for e in m["recovery"]] == channels
    assert [e["onset"] for e in m["recovery"]] == sorted(e["onset"] for e in m["recovery"])


# ---------------------------------------------------------------------------------------------
# Control
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("values", "total_variation"),
    [
        ([0.0, 1.0, 0.0, 1.0], 3.0),
        ([5.0, 5.0, 5.0], 0.0),
        ([-1.0, 2.0], 3.0),
        (list(np.linspace(0.0, 2.0, 101)), 2.0),
        ([0.0], 0.0),
    ],
)
def test_chattering_is_the_total_variation(values, total_variation):
    n = len(values)
    t, s, r, u = flight(n)
    for c in range(4):
        u[:, c] = np.asarray(values) * (c + 1)
    m = metrics(t, s, r, u)
    assert m["chattering"] == pytest.approx([total_variation * (c + 1) for c in range(4)], rel=1e-12, abs=1e-15)


@pytest.mark.parametrize(("amplitude", "cycles"), [(1.0, 1), (0.5, 3), (2.0, 2)])
def test_chattering_of_a_sine_is_four_amplitudes_per_cycle(amplitude, cycles):
    n = 1000 * cycles + 1  # the grid hits every peak
    t = np.arange(n) / 1000.0
    _, s, r, u = flight(n)
    u[:, 2] = amplitude * np.sin(2 * math.pi * t)
    m = compute_metrics(t, s, r, u, P, None)
    assert m["chattering"][2] == pytest.approx(4 * amplitude * cycles, rel=1e-9)


def test_control_effort():
    n, h = 201, 0.005
    t, s, r, u = flight(n, h)
    u[:, 1:] = [0.1, -0.2, 0.3]
    m = metrics(t, s, r, u)
    expected = [HOVER**2 * n * h, 0.01 * n * h, 0.04 * n * h, 0.09 * n * h]
    assert m["control_effort"] == pytest.approx(expected, rel=1e-12)


def test_single_sample_has_zero_integrals():
    t, s, r, u = flight(1)
    r[:, 0] = 1.0
    m = metrics(t, s, r, u)
    assert m["pos_iae"] == [0.0, 0.0, 0.0]
    assert m["control_effort"] == [0.0, 0.0, 0.0, 0.0]
    assert m["chattering"] == [0.0, 0.0, 0.0, 0.0]
    assert m["pos_rms_total"] == 1.0


# ---------------------------------------------------------------------------------------------
# Rotor feasibility
# ---------------------------------------------------------------------------------------------


def test_hover_rotor_speeds():
    t, s, r, u = flight(51)
    w = rotor_squared_speeds(u, P)
    assert w.shape == (51, 4)
    assert w == pytest.approx(np.full((51, 4), HOVER / (4 * P.b)), rel=1e-14)
    m = metrics(t, s, r, u)
    assert m["rotor_speed_max"] == pytest.approx(math.sqrt(P.m * P.g / (4 * P.b)), rel=1e-14)
    assert 700 < m["rotor_speed_max"] < 800
    assert m["rotor_infeasible_share"] == 0.0
    assert m["rotor_negative_share"] == 0.0
    assert m["rotor_over_limit_share"] == 0.0


def test_inverse_mixer_inverts_the_forward_mixer():
    rng = np.random.default_rng(1)
    omega2 = rng.uniform(100.0**2, 1100.0**2, size=(20, 4))
    b, k, d = P.b, P.kappa, P.d
    control = np.stack(
        [
            b * omega2.sum(axis=1),
            d * b * (omega2[:, 0] - omega2[:, 2]),
            d * b * (omega2[:, 1] - omega2[:, 3]),
            k * (omega2[:, 0] + omega2[:, 2] - omega2[:, 1] - omega2[:, 3]),
        ],
        axis=1,
    )
    assert rotor_squared_speeds(control, P) == pytest.approx(omega2, rel=1e-9)


T_OVER = 4 * P.b * P.omega_max**2 * 1.1  # every rotor at 1.1 omega_max^2: over the limit
ROLL_NEG = 0.6 * HOVER * P.d  # at hover thrust: w1 = 2.2 T/(4b) (within the limit), w3 = -0.2 T/(4b)
YAW_NEG = 1.2 * P.kappa * HOVER / P.b  # at hover thrust: w1, w3 = 2.2 T/(4b), w2, w4 = -0.2 T/(4b)


@pytest.mark.parametrize(
    ("row", "fraction", "has_negative", "has_over"),
    [
        ([T_OVER, 0.0, 0.0, 0.0], 0.5, False, True),
        ([T_OVER, 0.0, 0.0, 0.0], 0.25, False, True),
        ([HOVER, ROLL_NEG, 0.0, 0.0], 0.5, True, False),
        ([HOVER, 0.0, -ROLL_NEG, 0.0], 0.3, True, False),
        ([HOVER, 0.0, 0.0, YAW_NEG], 0.2, True, False),
        ([4 * HOVER, 4 * HOVER * P.d, 0.0, 0.0], 0.1, True, True),
        ([-HOVER, 0.0, 0.0, 0.0], 1.0, True, False),
    ],
)
def test_rotor_infeasible_shares(row, fraction, has_negative, has_over):
    n = 100
    t, s, r, u = flight(n)
    k = round(fraction * n)
    u[:k] = row  # the rest hovers, which is feasible
    m = metrics(t, s, r, u)
    w = rotor_squared_speeds(np.array([row]), P)[0]
    assert bool(np.any(w < 0)) == has_negative
    assert bool(np.any(w > P.omega_max**2)) == has_over
    assert m["rotor_negative_share"] == pytest.approx(fraction if has_negative else 0.0)
    assert m["rotor_over_limit_share"] == pytest.approx(fraction if has_over else 0.0)
    assert m["rotor_infeasible_share"] == pytest.approx(fraction)
    speeds = np.sqrt(np.concatenate([w[w >= 0], [HOVER / (4 * P.b)] if k < n else []]))
    if speeds.size:
        assert m["rotor_speed_max"] == pytest.approx(float(np.max(speeds)), rel=1e-12)
    else:
        assert math.isnan(m["rotor_speed_max"])


def test_over_limit_speed_is_reported():
    t, s, r, u = flight(10)
    u[3, 0] = T_OVER
    m = metrics(t, s, r, u)
    assert m["rotor_speed_max"] == pytest.approx(P.omega_max * math.sqrt(1.1), rel=1e-12)
    assert m["rotor_over_limit_share"] == pytest.approx(0.1)


def test_rotor_speed_max_undefined_when_every_rotor_is_negative():
    t, s, r, u = flight(5)
    u[:, 0] = -1.0
    m = metrics(t, s, r, u)
    assert math.isnan(m["rotor_speed_max"])
    assert m["rotor_negative_share"] == 1.0


# ---------------------------------------------------------------------------------------------
# Inputs, results, table, docs
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "change",
    [
        {"t": np.zeros(0)},
        {"t": np.zeros((3, 1))},
        {"state": np.zeros((10, 11))},
        {"reference": np.zeros((9, 12))},
        {"control": np.zeros((10, 3))},
        {"t": np.arange(10)[::-1] * 0.1},
        {"t": np.full(10, np.nan)},
        {"params": "not params"},
        {"final_window": -1.0},
        {"recovery_band": float("nan")},
        {"onsets": [("x",)]},
    ],
)
def test_bad_inputs_raise_parameter_error(change):
    t, s, r, u = flight(10)
    args = {"t": t, "state": s, "reference": r, "control": u, "params": P, "onsets": None}
    args.update(change)
    with pytest.raises(ParameterError):
        compute_metrics(**args)


def test_returns_every_documented_key_with_plain_types():
    t, s, r, u = flight(50)
    m = metrics(t, s, r, u, {"x": 0.1})
    assert tuple(m) == METRIC_KEYS
    assert set(METRIC_UNITS) == set(METRIC_KEYS)
    for key, value in m.items():
        if key == "recovery":
            assert isinstance(value, list) and isinstance(value[0], dict)
        elif isinstance(value, list):
            assert all(type(v) is float for v in value)
            per_four = ("control_effort", "chattering", "rotor_at_min_share", "rotor_at_max_share")
            assert len(value) == (4 if key in per_four else 3)
        else:
            assert type(value) is float


def test_docs_define_every_key():
    text = DOCS.read_text()
    documented = set(re.findall(r"`([a-z_]+)`", text))
    missing = [k for k in METRIC_KEYS if k not in documented]
    assert not missing


def scenario(**kw) -> Scenario:
    return Scenario(name="t", trajectory=Harmonic(omega=0.1), initial_state=(0.0,) * 12, duration=2.0, **kw)


def sim_result(sc: Scenario, controller: str = "c", error: float = 0.0, status: str = "completed") -> SimResult:
    t, s, r, u = flight(201, 0.01)
    r[:, 0] = error
    return SimResult(
        scenario=sc,
        controller=controller,
        backend="python",
        t=t,
        state=s,
        reference=r,
        control=u,
        diagnostics={},
        status=status,
        t_end=float(t[-1]),
    )


def test_metrics_of_uses_the_non_zero_disturbances():
    disturbances = Disturbances(magnitude=(5.0, 0.0, 0.0, 0.0, 0.0, 2.0), onset=(1.5, 0.5, 0.5, 0.5, 0.5, 0.8))
    sc = scenario(disturbances=disturbances)
    assert onsets_of(sc) == [("x", 1.5), ("psi", 0.8)]
    res = sim_result(sc, error=0.1)
    m = metrics_of(res, recovery_band=0.2)
    entries = [(e["channel"], e["onset"], e["recovery_time"]) for e in m["recovery"]]
    assert entries == [("psi", 0.8, 0.0), ("x", 1.5, 0.0)]
    direct = compute_metrics(res.t, res.state, res.reference, res.control, sc.params, onsets_of(sc), recovery_band=0.2)
    assert m == direct
    assert metrics_of(res)["recovery"][0]["recovery_time"] is None  # 0.1 m is outside the default 0.05 m


def test_metrics_of_uses_the_scenario_vehicle():
    sc = scenario(params=QuadParams(b=2 * P.b))
    m = metrics_of(sim_result(sc))
    assert m["rotor_speed_max"] == pytest.approx(math.sqrt(HOVER / (8 * P.b)), rel=1e-12)


def test_metrics_table_rows_and_columns():
    sc = scenario(disturbances=Disturbances(magnitude=(5.0,) + (0.0,) * 5, onset=(1.0,) + (0.0,) * 5))
    a, b = sim_result(sc, "rbfnn-intsmc", 0.0), sim_result(sc, "pd-intsmc", 0.2, status="diverged")
    text = metrics_table([a, b], keys=("pos_rms_total", "recovery", "pos_rms"))
    lines = text.splitlines()
    assert len(lines) == 4  # header, rule, two rows
    assert "pos_rms_total [m]" in lines[0] and "recovery [s]" in lines[0]
    assert lines[2].startswith("rbfnn-intsmc") and lines[3].startswith("pd-intsmc")
    assert "diverged" in lines[3]
    assert "x:0" in lines[2] and "x:never" in lines[3]
    assert "0.2" in lines[3] and "[0.2, 0, 0]" in lines[3]


def test_metrics_table_prefers_stored_metrics_and_accepts_dicts():
    sc = scenario()
    a = sim_result(sc, "a", 0.1)
    a.metrics = {"pos_rms_total": 123.0}
    assert "123" in metrics_table(a, keys=("pos_rms_total",))
    table = metrics_table(
        {"one": {"pos_rms_total": 1.5}, "two": {"final_pos_error": math.nan}}, keys=("pos_rms_total", "final_pos_error")
    )
    rows = table.splitlines()[2:]
    assert rows[0].split() == ["one", "1.5", "-"]
    assert rows[1].split() == ["two", "-", "n/a"]
