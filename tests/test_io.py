"""Files of a flight: the per-sample CSV reads back to the arrays exactly; JSON keeps "never
recovered" apart from "not measured"."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np

import quadctl
from quadctl.io import load_csv, recovery_json, save_csv, save_metrics
from quadctl.model.labels import STATE_LABELS


def _short(name: str, duration: float) -> quadctl.Scenario:
    return quadctl.scenario(name).replace(duration=duration, disturbances=quadctl.Disturbances())


def test_csv_reads_back_to_the_arrays_exactly(tmp_path):
    r = quadctl.simulate(_short("paper-4.3", 3.0), controller="bs-nlhinf")
    path = save_csv(r, tmp_path / "flight.csv")
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][:13] == ["t", *STATE_LABELS]
    assert len(rows) == len(r.t) + 1 and {len(row) for row in rows} == {len(rows[0])}
    back = load_csv(path)
    assert np.array_equal(back["t"], r.t)
    assert np.array_equal(np.column_stack([back[s] for s in STATE_LABELS]), r.state)
    assert np.array_equal(np.column_stack([back[f"{s}_r"] for s in STATE_LABELS]), r.reference)
    assert np.array_equal(np.column_stack([back[c] for c in ("T", "tau1", "tau2", "tau3")]), r.control)
    assert np.array_equal(back["w_norm"], r.diagnostics["w_norm"])
    assert np.array_equal(back["flags"], r.diagnostics["flags"].astype(np.float64))
    assert all(float(x) == int(x) for x in (row[rows[0].index("flags")] for row in rows[1:]))


def test_non_finite_values_round_trip(tmp_path):
    r = quadctl.simulate(_short("paper-4.1", 0.01))
    r.state[1, 0], r.state[2, 1], r.state[3, 2] = np.nan, np.inf, -np.inf
    r.state[4, 3] = 5e-324  # the smallest subnormal
    back = load_csv(save_csv(r, tmp_path / "odd.csv"))
    assert np.array_equal(np.column_stack([back[s] for s in STATE_LABELS]), r.state, equal_nan=True)


def test_json_distinguishes_never_recovered_from_not_measured(tmp_path):
    s = quadctl.scenario("paper-4.1")
    # 100 Hz is too slow for the attitude gains: the flight diverges at 0.18 s, before every
    # disturbance onset, so no recovery is measured.
    diverged = quadctl.simulate(s.replace(rate_hz=100.0, substeps=4, gains={"filter_wn": 80.0}), record="metrics")
    assert diverged.status == "diverged"
    assert all(math.isnan(x["recovery_time"]) for x in diverged.metrics["recovery"])
    doc = json.loads(save_metrics(diverged, tmp_path / "d.json").read_text())
    assert {x["outcome"] for x in doc["metrics"]["recovery"]} == {"not measured"}
    assert all(x["recovery_time"] is None for x in doc["metrics"]["recovery"])

    flown = quadctl.simulate(s, record="metrics")
    entries = [
        dict(flown.metrics["recovery"][0], recovery_time=1.25),
        dict(flown.metrics["recovery"][1], recovery_time=None),
        dict(flown.metrics["recovery"][2], recovery_time=math.nan),
    ]
    doc = json.loads(
        save_metrics(dataclasses.replace(flown, metrics={"recovery": entries}), tmp_path / "f.json").read_text()
    )
    got = [(x["channel"], x["recovery_time"], x["outcome"]) for x in doc["metrics"]["recovery"]]
    assert got == [("x", 1.25, "recovered"), ("phi", None, "never"), ("y", None, "not measured")]
    assert recovery_json([]) == []
