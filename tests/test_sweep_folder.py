"""A sweep folder is owned by one sweep at a time (quadctl.studies.sweep_folder): concurrent
sweeps never mix, foreign or damaged chunks never become rows, a crash resumes bit for bit."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import quadctl
from quadctl import batch
from quadctl.studies.sweep_folder import LOCK, SweepFolder

BASE = quadctl.scenario("paper-4.1").replace(duration=0.3, disturbances=quadctl.Disturbances())
VARY = {"params.m": ("uniform", 0.6, 0.9)}
REFUSED = ("is in use by another sweep", "holds a sweep flown with other settings")


def alone(seed: int, n: int = 8) -> np.ndarray:
    return batch.monte_carlo(BASE, n, vary=VARY, seed=seed, chunk_size=2).table["pos_rms_total"]


def _race(folder, seeds, delays):
    """Two sweeps into ``folder`` on two threads; each returns its table column or the error."""
    out: list[object] = [None, None]
    go = threading.Barrier(2)

    def run(i: int) -> None:
        go.wait()
        time.sleep(delays[i])
        try:
            out[i] = batch.monte_carlo(BASE, 8, vary=VARY, seed=seeds[i], chunk_size=2, out_dir=folder)
        except quadctl.ParameterError as e:
            out[i] = e

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return out


@pytest.mark.parametrize("same_seed", [False, True], ids=["different seeds", "equal settings"])
def test_fifty_races_never_mix_a_folder(tmp_path, same_seed):
    expected = {1: alone(1), 2: alone(2)}
    outcomes = {"completed": 0, "refused": 0}
    for trial in range(50):
        folder = tmp_path / f"trial{trial}"
        seeds = (1, 1) if same_seed else (1, 2)
        delays = [(0.0, 0.0), (0.0, 0.002), (0.002, 0.0), (0.0, 0.01), (0.01, 0.0)][trial % 5]
        results = _race(folder, seeds, delays)
        for seed, r in zip(seeds, results, strict=True):
            if isinstance(r, quadctl.ParameterError):
                assert any(reason in str(r) for reason in REFUSED), r
                outcomes["refused"] += 1
            else:
                np.testing.assert_array_equal(r.table["pos_rms_total"], expected[seed])
                outcomes["completed"] += 1
        # What the folder holds afterwards is one sweep's, whole: resuming it gives its rows.
        doc = json.loads((folder / "manifest.json").read_text())
        owner = doc["settings"]["seed"]
        resumed = batch.monte_carlo(BASE, 8, vary=VARY, seed=owner, chunk_size=2, out_dir=folder)
        np.testing.assert_array_equal(resumed.table["pos_rms_total"], expected[owner])
        assert not list(folder.glob("*.tmp"))
    assert outcomes["completed"] >= 50


def test_two_processes_started_together_do_not_mix(tmp_path):
    code = textwrap.dedent(
        """
        import sys, quadctl
        from quadctl import batch
        base = quadctl.scenario("paper-4.1").replace(duration=0.3, disturbances=quadctl.Disturbances())
        try:
            r = batch.monte_carlo(base, 40, vary={"params.m": ("uniform", 0.6, 0.9)}, seed=int(sys.argv[2]),
                                  chunk_size=4, out_dir=sys.argv[1])
            print("completed", repr(list(r.table["pos_rms_total"])))
        except quadctl.ParameterError as e:
            print("refused", e)
        """
    )
    for trial in range(3):
        folder = tmp_path / f"trial{trial}"
        procs = [
            subprocess.Popen([sys.executable, "-c", code, str(folder), str(seed)], stdout=subprocess.PIPE, text=True)
            for seed in (1, 2)
        ]
        outs = [p.communicate(timeout=120)[0].strip() for p in procs]
        for seed, out in zip((1, 2), outs, strict=True):
            kind, _, rest = out.partition(" ")
            if kind == "completed":
                expected = batch.monte_carlo(BASE, 40, vary=VARY, seed=seed, chunk_size=4).table["pos_rms_total"]
                assert np.array_equal(np.array(eval(rest)), expected)  # noqa: S307 - our own child's repr
            else:
                assert kind == "refused" and any(reason in rest for reason in REFUSED), out


def test_a_second_sweep_into_a_held_folder_is_refused_at_once(tmp_path):
    settings = {"seed": 1}
    with SweepFolder(tmp_path, settings):
        t0 = time.monotonic()
        with pytest.raises(quadctl.ParameterError, match=f"in use by another sweep \\(process {os.getpid()}"):
            batch.monte_carlo(BASE, 2, out_dir=tmp_path)
        assert time.monotonic() - t0 < 1.0
    # Released: the lock file stays, but nobody holds it.
    assert (tmp_path / LOCK).exists()
    with SweepFolder(tmp_path, settings):
        pass


def test_a_lock_left_by_a_killed_sweep_is_not_stale(tmp_path):
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\nfrom quadctl.studies.sweep_folder import SweepFolder\nfrom pathlib import Path\n"
            "with SweepFolder(Path(sys.argv[1]), {'seed': 1}):\n    print('held', flush=True)\n    time.sleep(60)\n",
            str(tmp_path),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    with pytest.raises(quadctl.ParameterError, match="in use by another sweep"):
        SweepFolder(tmp_path, {"seed": 1}).__enter__()
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    with SweepFolder(tmp_path, {"seed": 1}):
        pass


def _sweep_then_chunk(tmp_path, start=2):
    first = batch.monte_carlo(BASE, 8, vary=VARY, seed=1, chunk_size=2, out_dir=tmp_path)
    return first, tmp_path / f"chunk_{start:08d}.json"


def test_a_foreign_chunk_is_refused_naming_the_file(tmp_path):
    _, chunk = _sweep_then_chunk(tmp_path / "a")
    batch.monte_carlo(BASE, 8, vary=VARY, seed=2, chunk_size=2, out_dir=tmp_path / "b")
    foreign = tmp_path / "b" / chunk.name
    chunk.write_text(foreign.read_text())
    with pytest.raises(quadctl.ParameterError, match=f"{chunk.name} belongs to another sweep"):
        batch.monte_carlo(BASE, 8, vary=VARY, seed=1, chunk_size=2, out_dir=tmp_path / "a")


@pytest.mark.parametrize(
    "damage",
    [
        lambda text: text[: len(text) // 2],  # truncated
        lambda text: text.replace('"index": 2', '"index": 3', 1),  # a row changed: checksum fails
        lambda text: "",
    ],
    ids=["truncated", "checksum", "empty"],
)
def test_a_damaged_chunk_is_flown_again_with_a_warning(tmp_path, damage):
    first, chunk = _sweep_then_chunk(tmp_path)
    chunk.write_text(damage(chunk.read_text()))
    with pytest.warns(UserWarning, match=chunk.name):
        again = batch.monte_carlo(BASE, 8, vary=VARY, seed=1, chunk_size=2, out_dir=tmp_path)
    np.testing.assert_array_equal(again.table["pos_rms_total"], first.table["pos_rms_total"])
    assert json.loads(chunk.read_text())["rows"][0]["index"] == 2  # rewritten whole


def test_a_sweep_killed_mid_way_resumes_bit_for_bit(tmp_path):
    base = quadctl.scenario("paper-4.1").replace(duration=10.0, disturbances=quadctl.Disturbances())
    code = textwrap.dedent(
        """
        import sys, quadctl
        from quadctl import batch
        base = quadctl.scenario("paper-4.1").replace(duration=10.0, disturbances=quadctl.Disturbances())
        batch.monte_carlo(base, 400, vary={"params.m": ("uniform", 0.6, 0.9)}, seed=4, chunk_size=8,
                          workers=1, out_dir=sys.argv[1], progress=False)
        """
    )
    child = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)])
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("chunk_*.json"))) < 2 and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.01)
    child.send_signal(signal.SIGKILL)
    child.wait()
    on_disk = len(list(tmp_path.glob("chunk_*.json")))
    assert 2 <= on_disk < 50
    n = 8 * (on_disk + 2)
    resumed = batch.monte_carlo(base, n, vary=VARY, seed=4, chunk_size=8, out_dir=tmp_path)
    fresh = batch.monte_carlo(base, n, vary=VARY, seed=4, chunk_size=8)
    for key in ("pos_rms_total", "status", "params.m"):
        np.testing.assert_array_equal(resumed.table[key], fresh.table[key])


@pytest.mark.parametrize("out_dir", ["", 3])
def test_out_dir_must_name_a_folder(out_dir):
    with pytest.raises(quadctl.ParameterError, match="out_dir must name a folder"):
        batch.monte_carlo(BASE, 2, out_dir=out_dir)
