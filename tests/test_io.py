"""Writing results: JSON keeps "never recovered" apart from "not measured"."""

from __future__ import annotations

import dataclasses
import json
import math

import quadctl
from quadctl.io import recovery_json, save_metrics


def test_json_distinguishes_never_recovered_from_not_measured(tmp_path):
    s = quadctl.scenario("paper-4.1")
    # 100 Hz is too slow for the attitude gains: the flight diverges at 0.13 s, before every
    # disturbance onset, so no recovery is measured.
    diverged = quadctl.simulate(s.replace(rate_hz=100.0, substeps=4), record="metrics")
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
