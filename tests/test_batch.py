"""Batch runs and Monte Carlo sweeps: the same numbers as single flights, whatever the workers
or chunking; failures reported in their rows; sweeps that resume from disk."""

from __future__ import annotations

import os

import numpy as np
import pytest

import quadctl
from quadctl import batch
from quadctl.studies.sweep_folder import settings_hash

BASE = quadctl.scenario("paper-4.1").replace(
    duration=6.0, disturbances=quadctl.Disturbances(magnitude=(5.0, 0, 0, 0, 0, 0), onset=(3.0, 0, 0, 0, 0, 0))
)
MASSES = (0.6, 0.7, 0.74, 0.8, 0.9)
VARY = {"params.m": ("uniform", 0.6, 0.9), "disturbances.onset.x": ("uniform", 1.0, 5.0)}


def _scenarios():
    return [BASE.replace(params={"m": m}) for m in MASSES]


def test_batch_metrics_equal_single_flights():
    b = batch.simulate(_scenarios(), workers=2)
    assert len(b) == len(MASSES) and b.results is None
    for i, s in enumerate(_scenarios()):
        single = quadctl.simulate(s, record="metrics")
        assert b.table["pos_rms_total"][i] == single.metrics["pos_rms_total"]
        rec = single.metrics["recovery"][0]["recovery_time"]
        assert b.table["recovery_x"][i] == (np.inf if rec is None else rec)
        assert b.table["status"][i] == "completed"
    assert b.table["recovery_y"][0] != b.table["recovery_y"][0]  # NaN: no disturbance on y


def test_results_do_not_depend_on_workers_or_chunks():
    one = batch.simulate(_scenarios(), workers=1, chunk_size=1)
    two = batch.simulate(_scenarios(), workers=2, chunk_size=3)
    for key in one.table:
        np.testing.assert_array_equal(one.table[key], two.table[key])


def test_full_and_decimated_recording():
    full = batch.simulate(_scenarios()[:2], workers=2, record="full")
    assert full.stacked("state").shape == (2, BASE.steps + 1, 12)
    dec = batch.simulate(_scenarios()[:2], workers=2, record=10)
    np.testing.assert_array_equal(dec.stacked("state"), full.stacked("state")[:, ::10])
    np.testing.assert_array_equal(dec.table["pos_rms_total"], full.table["pos_rms_total"])
    with pytest.raises(quadctl.ParameterError, match="metrics only"):
        batch.simulate(_scenarios()[:1]).stacked("state")


def test_one_controller_per_scenario():
    b = batch.simulate(_scenarios()[:2], controller=["rbfnn-intsmc", "pd-intsmc"])
    assert list(b.table["controller"]) == ["rbfnn-intsmc", "pd-intsmc"]
    with pytest.raises(quadctl.ParameterError, match="3 names for 2 scenarios"):
        batch.simulate(_scenarios()[:2], controller=["pd-intsmc"] * 3)


def test_monte_carlo_is_reproducible_and_rerunnable():
    a = batch.monte_carlo(BASE, 10, vary=VARY, seed=7, workers=1, chunk_size=3)
    b = batch.monte_carlo(BASE, 10, vary=VARY, seed=7, workers=2, chunk_size=10)
    for key in a.table:
        np.testing.assert_array_equal(a.table[key], b.table[key])
    masses = a.table["params.m"]
    assert len(set(masses)) == 10 and masses.min() >= 0.6 and masses.max() <= 0.9
    # Any run alone, from its index.
    s7 = batch.run_scenario(BASE, 7, VARY, seed=7)
    assert s7.params.m == masses[7] and s7.disturbances.onset[0] == a.table["disturbances.onset.x"][7]
    alone = quadctl.simulate(s7, record="metrics")
    assert alone.metrics["pos_rms_total"] == a.table["pos_rms_total"][7]
    other = batch.monte_carlo(BASE, 10, vary=VARY, seed=8, workers=2)
    assert not np.array_equal(other.table["params.m"], masses)


def test_noise_seeds_are_derived_per_run():
    s = quadctl.scenario("paper-4.2").replace(duration=2.0, disturbances=quadctl.Disturbances())
    r = batch.monte_carlo(s, 4, seed=3)
    seeds = r.table["noise_seed"]
    assert len(set(seeds)) == 4
    assert batch.run_scenario(s, 2, seed=3).noise.seed == quadctl._core.derive_seed(3, 2)
    assert len(set(r.table["pos_rms_total"])) == 4  # different noise, different flights


def test_a_diverging_run_is_reported_in_its_row():
    vary = {"gains.adapt": ("choice", [100.0, 1e5])}
    r = batch.monte_carlo(BASE, 8, vary=vary, seed=1, workers=2)
    bad = r.table["gains.adapt"] == 1e5
    assert bad.any() and (~bad).any()
    assert set(r.table["status"][bad]) == {"diverged"}
    assert set(r.table["status"][~bad]) == {"completed"}
    assert list(r.failed) == list(r.table["index"][bad])
    assert all("left the flight envelope" in m for m in r.table["message"][bad])
    assert np.isfinite(r.table["pos_rms_total"][~bad]).all()


def test_sweep_resumes_from_its_chunk_files(tmp_path):
    first = batch.monte_carlo(BASE, 9, vary=VARY, seed=2, chunk_size=3, out_dir=tmp_path)
    files = sorted(tmp_path.glob("chunk_*.json"))
    assert [f.name for f in files] == ["chunk_00000000.json", "chunk_00000003.json", "chunk_00000006.json"]
    stamps = {f.name: f.stat().st_mtime_ns for f in files}
    (tmp_path / "chunk_00000003.json").unlink()  # as if interrupted before this chunk finished
    again = batch.monte_carlo(BASE, 9, vary=VARY, seed=2, chunk_size=3, out_dir=tmp_path)
    assert (tmp_path / "chunk_00000000.json").stat().st_mtime_ns == stamps["chunk_00000000.json"]
    assert (tmp_path / "chunk_00000006.json").stat().st_mtime_ns == stamps["chunk_00000006.json"]
    assert (tmp_path / "chunk_00000003.json").exists()
    for key in first.table:
        if first.table[key].dtype == object:
            assert list(first.table[key]) == list(again.table[key])
        else:
            np.testing.assert_array_equal(first.table[key], again.table[key])


def test_memory_per_flight_is_planned():
    assert batch.bytes_per_flight(BASE, "full") == (BASE.steps + 1) * 417
    assert batch.bytes_per_flight(BASE, 10) == (BASE.steps // 10 + 1) * 417
    assert batch.bytes_per_flight(BASE, "metrics") == 0
    full = quadctl.simulate(BASE)
    arrays = [full.t, full.state, full.reference, full.control, *full.diagnostics.values()]
    arrays += [full.rotor_commands, full.rotor_speeds]
    assert sum(a.nbytes for a in arrays) == batch.bytes_per_flight(BASE, "full")


@pytest.mark.parametrize(
    ("vary", "match"),
    [
        ({"params.mass": 1.0}, r"QuadParams has no field 'mass'"),
        ({"wings.span": 1.0}, r"unknown parameter 'wings.span'"),
        ({"params.m": ("triangular", 0, 1)}, r"unknown distribution 'triangular'"),
        ({"params.m": ("uniform", 1)}, r"bad arguments for 'uniform'"),
        ({"disturbances.onset.w": 1.0}, r"unknown channel 'w'"),
        ({"params.m": "heavy"}, r"must be a number, a callable"),
        ({"params.m": ("uniform", 0.6, 0.9), "wings.span": 1.0}, r"unknown parameter 'wings.span'"),
        ({"params.m": ("uniform", -2.0, -1.0), "gains.kp": 1.0}, r"Gains has no field 'kp'"),
    ],
)
def test_bad_sweeps_fail_before_anything_runs(vary, match):
    with pytest.raises(quadctl.ParameterError, match=match):
        batch.monte_carlo(BASE, 5, vary=vary)


def test_an_invalid_draw_fails_its_row_and_the_sweep_goes_on():
    """``normal(0.74, 0.5)`` gives a negative mass now and then: those runs are not flown, their
    rows say why, and every other run equals the same run flown alone."""
    vary = {"params.m": ("normal", 0.74, 0.5)}
    r = batch.monte_carlo(BASE.replace(duration=4.0), 12, vary=vary, seed=4, workers=2, chunk_size=5)
    m = r.table["params.m"]
    bad = m <= 0
    assert 0 < bad.sum() < 12, m
    assert set(r.table["status"][bad]) == {"invalid"}
    for i in np.flatnonzero(bad):
        v = float(m[i])
        assert r.table["message"][i] == f"params.m = {v!r}: QuadParams.m must be finite and > 0, got {v!r}"
        assert np.isnan(r.table["pos_rms_total"][i])
        with pytest.raises(batch.InvalidDraw, match="QuadParams.m must be finite and > 0"):
            batch.run_scenario(BASE.replace(duration=4.0), int(i), vary, seed=4)
    assert list(r.failed) == list(np.flatnonzero(bad | (r.table["status"] != "completed")))
    good = int(np.flatnonzero(~bad)[0])
    alone = quadctl.simulate(batch.run_scenario(BASE.replace(duration=4.0), good, vary, seed=4), record="metrics")
    assert r.table["pos_rms_total"][good] == alone.metrics["pos_rms_total"]
    # With recorded arrays, an invalid run has an empty SimResult with its status.
    full = batch.monte_carlo(BASE.replace(duration=4.0), 12, vary=vary, seed=4, record=100)
    first_bad = int(np.flatnonzero(bad)[0])
    assert full.results[first_bad].status == "invalid" and len(full.results[first_bad].t) == 0
    assert len(full.results[good].t) == 41


def test_bad_batch_arguments():
    with pytest.raises(quadctl.ParameterError, match=r"workers must be an integer in \[1, 1024\]"):
        batch.simulate(_scenarios(), workers=0)
    with pytest.raises(quadctl.ParameterError, match=r"scenarios\[1\] must be a quadctl.Scenario"):
        batch.simulate([BASE, "paper-4.1"])
    with pytest.raises(quadctl.ParameterError, match="n must be an integer >= 1"):
        batch.monte_carlo(BASE, 0)


def test_sweep_on_a_dask_cluster_with_worker_processes(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            remote = batch.monte_carlo(
                BASE, 8, vary=VARY, seed=5, chunk_size=2, executor=client.get_executor(), out_dir=tmp_path
            )
            pids = set(client.run(os.getpid).values())
    assert len(pids) == 2 and os.getpid() not in pids
    assert len(list(tmp_path.glob("chunk_*.json"))) == 4
    local = batch.monte_carlo(BASE, 8, vary=VARY, seed=5, workers=2)
    for key in local.table:
        if local.table[key].dtype == object:
            assert list(local.table[key]) == list(remote.table[key])
        else:
            np.testing.assert_array_equal(local.table[key], remote.table[key])


def test_sweep_command_line(tmp_path, capsys):
    from quadctl.cli import main

    code = main(
        [
            "sweep",
            "paper-4.1",
            "--n",
            "4",
            "--vary",
            "params.m=uniform:0.6:0.9",
            "--controller",
            "pd-intsmc",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "pd-intsmc: 4 flights, 0 did not complete" in out
    assert (tmp_path / "paper-4.1_pd-intsmc.csv").read_text().count("\n") == 5
    assert (tmp_path / "paper-4.1_summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_metrics_only_sweeps_fit_in_memory():
    """Memory is planned: in metrics-only mode a flight costs a table row, not its samples.
    Measured on 2,000 short flights with tracemalloc (Python-side allocations, numpy included);
    10,000 flights must stay far below 1 GB (docs/batch.md: 166 MiB peak RSS for 10,000 flights
    of the full 40 s paper-4.1)."""
    import tracemalloc

    s = quadctl.scenario("paper-4.1").replace(duration=0.05, disturbances=quadctl.Disturbances())
    tracemalloc.start()
    r = batch.monte_carlo(s, 2000, vary={"params.m": ("uniform", 0.6, 0.9)}, workers=2, chunk_size=500)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(r) == 2000
    per_flight = peak / 2000
    assert per_flight < 20_000, f"{per_flight:.0f} bytes per flight"
    assert 10_000 * per_flight < 1e9 / 5


def test_a_sweep_folder_knows_what_it_holds(tmp_path):
    """Resuming with other settings is refused, naming the setting; the same settings (and a
    larger n) resume."""
    import json

    first = batch.monte_carlo(BASE, 4, vary=VARY, seed=1, chunk_size=3, out_dir=tmp_path)
    doc = json.loads((tmp_path / batch.MANIFEST).read_text())
    manifest = doc["settings"]
    assert doc["sweep"] == settings_hash(manifest)
    assert manifest["seed"] == 1 and manifest["chunk_size"] == 3 and manifest["controller"] == "rbfnn-intsmc"
    assert manifest["vary"] == {"disturbances.onset.x": ["uniform", 1.0, 5.0], "params.m": ["uniform", 0.6, 0.9]}
    assert manifest["scenario_sha256"] == batch.scenario_hash(BASE) and manifest["record"] == "metrics"
    assert manifest["quadctl_version"] == quadctl.__version__
    refused = [
        (dict(seed=2), r"\(seed differs: seed was 1, this call has 2\)"),
        (dict(chunk_size=2), r"chunk_size was 3, this call has 2"),
        (dict(controller="pd-intsmc"), r"controller was 'rbfnn-intsmc'"),
        (dict(record=10), r"record was 'metrics', this call has 10"),
        (dict(vary={"params.m": ("uniform", 0.6, 0.95)}), r"vary differs"),
        (dict(scenario=BASE.replace(params={"m": 0.8})), r"the scenario differs: scenario_sha256 was"),
    ]
    for change, match in refused:
        kwargs = dict(scenario=BASE, n=4, vary=VARY, seed=1, chunk_size=3, out_dir=tmp_path) | change
        with pytest.raises(quadctl.ParameterError, match=match):
            batch.monte_carlo(**kwargs)
    # A renamed scenario is the same flight; a larger n extends the sweep, refilling the
    # short last chunk.
    again = batch.monte_carlo(BASE.replace(name="renamed"), 7, vary=VARY, seed=1, chunk_size=3, out_dir=tmp_path)
    assert list(again.table["index"]) == list(range(7))
    np.testing.assert_array_equal(again.table["pos_rms_total"][:4], first.table["pos_rms_total"])
    alone = batch.monte_carlo(BASE, 7, vary=VARY, seed=1, chunk_size=3)
    np.testing.assert_array_equal(again.table["pos_rms_total"], alone.table["pos_rms_total"])


def test_a_folder_of_unknown_chunks_is_refused(tmp_path):
    (tmp_path / "chunk_00000000.json").write_text("[]")
    with pytest.raises(quadctl.ParameterError, match="no manifest.json"):
        batch.monte_carlo(BASE, 2, out_dir=tmp_path)


def test_csv_goes_through_the_csv_module(tmp_path):
    import csv

    b = batch.BatchResult(
        table={
            "index": np.array([0, 1]),
            "message": np.array(['state x = 1e3, "far" away', "line\nbreak"], dtype=object),
            "recovery_x": np.array([np.inf, np.nan]),
            "pos_rms_total": np.array([0.1 + 0.2, 1e-300]),
        }
    )
    rows = list(csv.reader(b.to_csv(tmp_path / "t.csv").open(newline="")))
    assert rows[0] == ["index", "message", "recovery_x", "pos_rms_total"]
    assert rows[1] == ["0", 'state x = 1e3, "far" away', "inf", repr(0.1 + 0.2)]
    assert rows[2] == ["1", "line\nbreak", "nan", "1e-300"]
    assert float(rows[1][3]) == 0.1 + 0.2
