"""Recordings that do not fit are refused up front, and an allocation the core cannot make is an
error, never an abort of the interpreter."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import quadctl
from quadctl import batch
from quadctl.flights import memory

LIMIT = 3 * 2**30  # a 3 GiB address space: the interpreter and numpy fit, 7 GB of arrays do not


def _run(code: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)


def _run_limited(code: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter whose address space is limited to ``LIMIT``."""
    prelude = f"import resource\nresource.setrlimit(resource.RLIMIT_AS, ({LIMIT}, {LIMIT}))\n"
    return _run(prelude + textwrap.dedent(code))


def test_a_flight_too_large_for_the_memory_limit_is_refused_cleanly():
    """The issue's failure: 20,000 s at 1 kHz, recorded in full, is 8.34 GB of arrays; under a
    3 GiB limit it used to abort the interpreter (exit 134)."""
    available, _ = memory.available_memory()
    if available is not None and available < 4e9:
        pytest.skip("this machine has less than 4 GB free: the address-space limit would not be the tightest")
    out = _run_limited(
        """
        import sys, quadctl
        try:
            quadctl.simulate(quadctl.scenario("paper-4.1").replace(duration=20000.0))
        except quadctl.ParameterError as e:
            print(e)
            sys.exit(3)
        """
    )
    assert out.returncode == 3, out.stderr
    message = out.stdout.strip()
    assert "would record 8.34 GB of arrays" in message and "(RLIMIT_AS)" in message, message
    # The suggestion fits in half of what is left: record=10 keeps 834 MB.
    assert 'use record=10 (every 10th sample: 834 MB) or record="metrics"' in message, message


def test_the_core_turns_a_failed_reservation_into_an_error():
    """Past the Python check (the core called directly), the core's try_reserve fails and the
    flight is refused with a ParameterError; the interpreter goes on."""
    out = _run_limited(
        """
        import sys, quadctl
        from quadctl.model.config import flight_config, gains_config
        s = quadctl.scenario("paper-4.1").replace(duration=20000.0)
        try:
            quadctl._core.simulate(flight_config(s), gains_config(s.gains), "rbfnn-intsmc", 1)
        except quadctl.ParameterError as e:
            print(e)
        r = quadctl.simulate(s.replace(duration=40.0))
        print(r.status)
        sys.exit(3)
        """
    )
    assert out.returncode == 3, out.stderr
    first, second = out.stdout.strip().splitlines()
    assert first.startswith("could not reserve 8.34 GB for the recorded arrays of this flight"), first
    assert "record=k" in first and second == "completed"


def test_noise_blocks_that_do_not_fit_are_errors():
    out = _run_limited(
        """
        import sys, quadctl
        try:
            quadctl._core.noise_block(1, 100_000_000)
        except quadctl.ParameterError as e:
            print(e)
            sys.exit(3)
        """
    )
    assert out.returncode == 3, out.stderr
    assert "could not reserve 4.80 GB for 100000000 periods" in out.stdout


def test_available_memory_is_the_smallest_limit(tmp_path, monkeypatch):
    proc, cg = tmp_path / "proc", tmp_path / "cgroup"
    (proc / "self").mkdir(parents=True)
    (proc / "meminfo").write_text("MemTotal: 16000000 kB\nMemAvailable:    8000000 kB\n")
    (proc / "self" / "status").write_text("Name: python\nVmSize:   1000000 kB\n")
    assert memory.available_memory(proc, cg) == (8000000 * 1024, "MemAvailable")
    # cgroup v2, limit on the parent: 4 GB - (1.5 GB used - 0.5 GB inactive file cache).
    (proc / "self" / "cgroup").write_text("0::/user.slice/job\n")
    (cg / "user.slice" / "job").mkdir(parents=True)
    (cg / "user.slice" / "job" / "memory.max").write_text("max\n")
    (cg / "user.slice" / "job" / "memory.current").write_text("1500000000\n")
    (cg / "user.slice" / "memory.max").write_text("4000000000\n")
    (cg / "user.slice" / "memory.current").write_text("1500000000\n")
    (cg / "user.slice" / "memory.stat").write_text("anon 900000000\ninactive_file 500000000\n")
    assert memory.available_memory(proc, cg) == (3_000_000_000, "cgroup limit")
    # cgroup v1.
    (proc / "self" / "cgroup").write_text("12:cpu,cpuacct:/x\n4:memory:/docker/abc\n")
    v1 = cg / "memory" / "docker" / "abc"
    v1.mkdir(parents=True)
    (v1 / "memory.limit_in_bytes").write_text("2000000000\n")
    (v1 / "memory.usage_in_bytes").write_text("1200000000\n")
    (v1 / "memory.stat").write_text("total_inactive_file 200000000\n")
    assert memory.available_memory(proc, cg) == (1_000_000_000, "cgroup limit")
    # The address-space limit, less what the process already maps.
    import resource

    monkeypatch.setattr(resource, "getrlimit", lambda which: (1_500_000_000, resource.RLIM_INFINITY))
    assert memory.available_memory(proc, cg) == (1_500_000_000 - 1024 * 1000000, "RLIMIT_AS")
    # Nothing readable: nothing refused.
    monkeypatch.setattr(resource, "getrlimit", lambda which: (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    assert memory.available_memory(tmp_path / "none", tmp_path / "none") == (None, "")


def test_batches_and_sweeps_are_checked_before_they_fly(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: (100_000_000, "MemAvailable"))
    s = quadctl.scenario("paper-4.1")  # 16.7 MB a flight in full
    assert batch.bytes_per_flight(s, "full") == 40_001 * 417
    with pytest.raises(quadctl.ParameterError, match=r"batch.simulate of 8 flights would record 133 MB"):
        batch.simulate([s] * 8, record="full")
    with pytest.raises(quadctl.ParameterError, match=r"monte_carlo of 100 flights would record 1.67 GB.*record=50"):
        batch.monte_carlo(s, 100, record="full")
    with pytest.raises(quadctl.ParameterError, match=r"backend='rust' with record=k"):
        quadctl.simulate(s.replace(duration=400.0), backend="reference")
    # Metrics only records nothing: never refused.
    assert len(batch.simulate([s] * 2, record="metrics")) == 2


def _count_readings(monkeypatch, available: int) -> list[int]:
    """Make the memory check read `available` bytes, from no cached reading, and return the
    list that grows by one at each reading."""
    reads: list[int] = []

    def reader():
        reads.append(1)
        return available, "MemAvailable"

    monkeypatch.setattr(memory, "available_memory", reader)
    monkeypatch.setattr(memory, "_recent", None)
    return reads


def test_a_reading_serves_small_recordings_for_a_second(monkeypatch):
    """Reading the limits costs about ten files: a loop of small recorded flights reads them
    once a second; a recording of more than an eighth of the last reading, or a changed reader,
    reads them again."""
    reads = _count_readings(monkeypatch, 80_000_000)
    s = quadctl.scenario("paper-4.1").replace(duration=1.0, disturbances=quadctl.Disturbances())
    for _ in range(20):
        quadctl.simulate(s)  # 0.42 MB each
    assert len(reads) == 1
    big = s.replace(duration=40.0)  # 16.7 MB: more than an eighth of 80 MB, so read again
    quadctl.simulate(big)
    assert len(reads) == 2
    with pytest.raises(quadctl.ParameterError, match="would record 167 MB"):
        quadctl.simulate(big.replace(duration=400.0))
    assert len(reads) == 3
    monkeypatch.setattr(memory, "_RECENT_SECONDS", 0.0)
    quadctl.simulate(s)
    assert len(reads) == 4


def test_recordings_approved_from_one_reading_add_up_to_at_most_it(monkeypatch):
    """Each recording approved from a cached reading is deducted from it, and a changed
    address-space limit reads again."""
    reads = _count_readings(monkeypatch, 40_000_000)
    approved = 0
    for _ in range(12):
        memory.check_recording(lambda k: 4_000_000, 1, "a test recording")
        approved += 4_000_000
    # 4 MB is an eighth of 32 MB: a reading of 40 MB serves its own check and then the next
    # ones while 32 MB are left (36, then 32): three recordings a reading, 12 MB of its 40.
    assert len(reads) == 4, len(reads)
    assert approved == 48_000_000
    before = len(reads)
    memory.check_recording(lambda k: 1_000, 1, "a test recording")
    assert len(reads) == before
    monkeypatch.setattr(memory, "_address_space_limit", lambda: 123)
    memory.check_recording(lambda k: 1_000, 1, "a test recording")
    assert len(reads) == before + 1


def test_the_kept_recording_memory_counts_as_available():
    """The core keeps the memory of the last dropped recording for the next one: under an
    address-space limit that leaves room for one 100 MB recording, the same flight runs again
    after the first is dropped, a second ago or not."""
    out = _run(
        """
        import resource, sys, time, quadctl
        size = next(int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmSize:"))
        limit = size + 160 * 2**20
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        s = quadctl.scenario("paper-4.1").replace(duration=240.0)  # 100 MB recorded
        quadctl.simulate(s)
        kept = quadctl._core.spare_recording_bytes()
        time.sleep(1.1)
        r = quadctl.simulate(s)
        print(kept, r.status)
        """
    )
    assert out.returncode == 0, out.stderr
    kept, status = out.stdout.split()
    assert int(kept) >= 100_000_000 and status == "completed", out.stdout


def test_a_dropped_recording_is_the_next_ones_memory():
    """The memory of a recording whose arrays are gone is kept for the next flight: no fresh
    pages to fault in (a 10 s flight records 4.2 MB: about 1,000 pages if fresh), while a
    recording still alive keeps its own."""
    import resource

    s = quadctl.scenario("paper-4.1").replace(duration=10.0, disturbances=quadctl.Disturbances())
    quadctl.simulate(s)  # dropped at once: its memory is the spare now
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(3):
        quadctl.simulate(s)
    faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 3
    assert faults < 100, faults
    kept = quadctl.simulate(s)
    snapshot = kept.state.copy()
    other = quadctl.simulate(s.replace(initial_state=[0.1] * 6 + [0.0] * 6))
    assert not np.shares_memory(kept.state, other.state)
    np.testing.assert_array_equal(kept.state, snapshot)
