"""Ctrl-C stops flights, batches and sweeps within a second, raises KeyboardInterrupt, and leaves
a resumable sweep's finished chunks on disk.

Each test runs the work in a child process, sends it SIGINT once the work is under way and
measures the latency from the signal to the moment the child's ``except KeyboardInterrupt``
runs (``time.monotonic`` is the same clock in both processes on Linux). The core checks for
signals every 50 ms and a flight polls its abort flag every 1024 control periods (about
0.5 ms), so the latency is typically well under 0.1 s; the bound asserted is 1 s.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import quadctl
from quadctl import batch

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

BOUND_S = 1.0
VARY = {"params.m": ("uniform", 0.6, 0.9)}


def _start(code: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(condition, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError("the child did not get under way in time")
        time.sleep(0.01)


def _interrupt(child: subprocess.Popen) -> tuple[float, str, str]:
    """SIGINT now; returns the latency reported by the child and its output."""
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=30)
    caught = [line for line in out.splitlines() if line.startswith("caught ")]
    assert caught, f"no KeyboardInterrupt in the child: {out!r} {err!r}"
    return float(caught[0].split()[1]) - sent, out, err


def test_ctrl_c_stops_a_sweep_and_keeps_its_finished_chunks(tmp_path):
    """6,000 flights of the 40 s paper-4.1 (about a minute): interrupted once the first chunks
    are on disk."""
    child = _start(
        """
        import sys, time, quadctl
        from quadctl import batch
        try:
            batch.monte_carlo(quadctl.scenario("paper-4.1"), 6000, vary={"params.m": ("uniform", 0.6, 0.9)},
                              seed=1, workers=2, chunk_size=16, out_dir=sys.argv[1], progress=False)
        except KeyboardInterrupt:
            print("caught", time.monotonic(), flush=True)
            sys.exit(5)
        print("finished")
        """,
        str(tmp_path),
    )
    _wait_for(lambda: len(list(tmp_path.glob("chunk_*.json"))) >= 2)
    latency, out, err = _interrupt(child)
    print(f"sweep: stopped {latency * 1000:.0f} ms after SIGINT")
    assert child.returncode == 5, err
    assert latency < BOUND_S
    chunks = sorted(tmp_path.glob("chunk_*.json"))
    assert 2 <= len(chunks) < 6000 // 16 and not list(tmp_path.glob("*.tmp"))
    # The chunks on disk are complete and equal to the same runs flown afresh; a call with the
    # same settings resumes from them without flying them again.
    stamps = [c.stat().st_mtime_ns for c in chunks]
    n = 16 * len(chunks)
    s = quadctl.scenario("paper-4.1")
    resumed = batch.monte_carlo(s, n, vary=VARY, seed=1, workers=2, chunk_size=16, out_dir=tmp_path)
    assert [c.stat().st_mtime_ns for c in chunks] == stamps
    fresh = batch.monte_carlo(s, 32, vary=VARY, seed=1, workers=2, chunk_size=16)
    np.testing.assert_array_equal(resumed.table["pos_rms_total"][:32], fresh.table["pos_rms_total"])
    assert len(json.loads(chunks[0].read_text())["rows"]) == 16


def test_ctrl_c_stops_one_long_flight():
    """One 20,000 s flight (about 10 s of work, metrics only): the flight itself polls."""
    child = _start(
        """
        import sys, time, quadctl
        s = quadctl.scenario("paper-4.1").replace(duration=20000.0)
        print("start", flush=True)
        try:
            quadctl.simulate(s, record="metrics")
        except KeyboardInterrupt:
            print("caught", time.monotonic(), flush=True)
            sys.exit(5)
        print("finished")
        """
    )
    assert child.stdout.readline().strip() == "start"
    time.sleep(0.3)
    latency, out, err = _interrupt(child)
    print(f"flight: stopped {latency * 1000:.0f} ms after SIGINT")
    assert child.returncode == 5, err
    assert latency < BOUND_S and "finished" not in out


def test_quadctl_sweep_exits_130_with_one_line(tmp_path):
    child = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quadctl",
            "sweep",
            "paper-4.1",
            "--n",
            "6000",
            "--workers",
            "2",
            "--out",
            str(tmp_path),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, COLUMNS="100"),
    )
    manifest = Path(tmp_path) / "chunks" / "rbfnn-intsmc" / batch.MANIFEST
    _wait_for(manifest.exists)
    time.sleep(0.2)
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=30)
    elapsed = time.monotonic() - sent
    print(f"quadctl sweep: exited {elapsed * 1000:.0f} ms after SIGINT")
    assert child.returncode == 130
    assert elapsed < BOUND_S + 1.0  # includes the interpreter's exit
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1].split("\r")[-1]
    assert last.startswith("quadctl sweep: interrupted; 0 finished chunks are kept in ")
    assert last.endswith("run the same command again to resume")
