"""Memory a recording takes, and whether it fits: a flight or a batch that would record more
than this process can still allocate is refused up front with a :class:`ParameterError` that
names the size and suggests ``record=k`` or ``"metrics"``, instead of being killed halfway
(or, before, aborting the interpreter).

What "can still allocate" means (:func:`available_memory`): the smallest of

- ``MemAvailable`` of ``/proc/meminfo``: the kernel's estimate of what can be allocated
  without swapping (free memory plus reclaimable caches);
- the address-space limit ``RLIMIT_AS`` (``ulimit -v``, ``resource.setrlimit``) less the
  process's current virtual size (``VmSize`` of ``/proc/self/status``);
- the memory limit of the process's cgroup (``memory.max`` in cgroup v2,
  ``memory.limit_in_bytes`` in v1, the tightest of the process's cgroup and its ancestors)
  less its working set (usage less the inactive file cache, which the kernel reclaims first).

A source that cannot be read (another operating system, no limit set) is left out; when none
can be read, nothing is refused. A reading serves the checks of the next second for recordings
of at most an eighth of what is left of it, each deducted (a loop of short recorded flights does
not read ten files a flight); a changed address-space limit reads again.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

try:
    import resource
except ImportError:  # pragma: no cover - not POSIX
    resource = None  # type: ignore[assignment]

from .. import _core
from ..errors import ParameterError

__all__ = [
    "STATE_BYTES_PER_SAMPLE",
    "bytes_per_flight",
    "recorded_bytes",
    "available_memory",
    "check_recording",
    "format_bytes",
    "record_every",
    "ROW_BYTES",
    "check_rows",
]

STATE_BYTES_PER_SAMPLE: int = _core.BYTES_PER_SAMPLE
"""Bytes a recorded sample takes in a :class:`~quadctl.SimResult` (t, state, reference, control,
diagnostics, rotor commands and speeds): 417, the core's ``TrajectoryRecorder::BYTES_PER_SAMPLE``."""


def bytes_per_flight(scenario, record: str | int = "full") -> int:
    """Memory the arrays of one flight of ``scenario`` take with recording mode ``record``
    (the metrics row adds about 1 kB in every mode)."""
    return recorded_bytes(scenario.steps, record_every(record))


ROW_BYTES = 12_000
"""What a batch's row of metrics takes while the batch collects its rows (about 90 values in a
dict, then the table's columns): the peak of ``tracemalloc`` over a metrics-only sweep of 8,000
flights, rounded up (``python3 benches/row_bytes.py``)."""


def check_rows(n: int, what: str) -> None:
    """Refuse a batch of ``n`` flights whose rows alone would not fit in memory, before anything
    flies (a sweep of 10**9 flights would otherwise fly for hours while its rows fill memory).
    The message names the size and says how to split the sweep."""
    needed = n * ROW_BYTES
    available, source = available_memory()
    if available is None or needed <= available:
        return
    fits = max(1, available // (2 * ROW_BYTES))
    raise ParameterError(
        f"{what} would keep {format_bytes(needed)} of metrics rows ({n:,} flights of {ROW_BYTES:,} bytes), more than "
        f"the {format_bytes(available)} this process can still allocate ({source}); fly at most about {fits:,} "
        "flights a call (a sweep with out_dir resumes and extends: call it again with a larger n)",
        "n",
    )


def record_every(record: object) -> int | None:
    """Decimation of a ``record=`` argument: ``"full"`` is 1, an integer ``k >= 1`` keeps every
    k-th sample, ``"metrics"`` (``None``) keeps no samples at all, only the metrics."""
    if record == "full":
        return 1
    if record == "metrics":
        return None
    if isinstance(record, (int, np.integer)) and not isinstance(record, bool) and record >= 1:
        return int(record)
    raise ParameterError(f"record must be 'full', 'metrics' or an integer >= 1, got {record!r}")


def recorded_bytes(steps: int, every: int | None) -> int:
    """Bytes of the arrays of a flight of ``steps`` control periods keeping every ``every``-th
    sample (``None``: none)."""
    return 0 if every is None else (steps // every + 1) * STATE_BYTES_PER_SAMPLE


def format_bytes(n: float) -> str:
    """``n`` bytes in words: ``"14.1 MB"``, ``"7.06 GB"``."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} bytes"


def _read(path: Path) -> str | None:
    try:
        return path.read_text()
    except OSError:
        return None


def _meminfo_available(proc: Path) -> int | None:
    text = _read(proc / "meminfo")
    for line in (text or "").splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) * 1024
    return None


def _rlimit_headroom(proc: Path) -> int | None:
    if resource is None:  # pragma: no cover - not POSIX
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    size = 0
    for line in (_read(proc / "self" / "status") or "").splitlines():
        if line.startswith("VmSize:"):
            size = int(line.split()[1]) * 1024
    return max(0, soft - size)


def _number(text: str | None) -> int | None:
    text = (text or "").strip()
    return int(text) if text.isdigit() else None


def _stat(text: str | None, key: str) -> int:
    for line in (text or "").splitlines():
        name, _, value = line.partition(" ")
        if name == key and value.strip().isdigit():
            return int(value)
    return 0


def _cgroup_headroom(proc: Path, root: Path) -> int | None:
    """The tightest ``limit - working set`` of the process's memory cgroup and its ancestors."""
    best = None
    for line in (_read(proc / "self" / "cgroup") or "").splitlines():
        _, controllers, path = line.split(":", 2)
        if controllers == "":  # cgroup v2: "0::/path"
            folder, limit, usage, inactive = root, "memory.max", "memory.current", "inactive_file"
        elif "memory" in controllers.split(","):  # cgroup v1: "N:memory:/path"
            folder, limit, usage = root / "memory", "memory.limit_in_bytes", "memory.usage_in_bytes"
            inactive = "total_inactive_file"
        else:
            continue
        parts = [p for p in path.strip("/").split("/") if p]
        for depth in range(len(parts), -1, -1):
            here = folder.joinpath(*parts[:depth])
            cap = _number(_read(here / limit))
            used = _number(_read(here / usage))
            if cap is None or used is None or cap >= 1 << 60:  # "max", or v1's "no limit"
                continue
            working = max(0, used - _stat(_read(here / "memory.stat"), inactive))
            headroom = max(0, cap - working)
            best = headroom if best is None else min(best, headroom)
    return best


def available_memory(proc: str | os.PathLike[str] = "/proc", cgroup_root: str | os.PathLike[str] = "/sys/fs/cgroup"):
    """``(bytes, source)``: what this process can still allocate and what sets that limit
    (``"MemAvailable"``, ``"RLIMIT_AS"`` or ``"cgroup limit"``), or ``(None, "")`` if no source
    can be read. ``proc`` and ``cgroup_root`` are for tests."""
    proc, root = Path(proc), Path(cgroup_root)
    found = [
        (value, source)
        for value, source in (
            (_meminfo_available(proc), "MemAvailable"),
            (_rlimit_headroom(proc), "RLIMIT_AS"),
            (_cgroup_headroom(proc, root), "cgroup limit"),
        )
        if value is not None
    ]
    return min(found) if found else (None, "")


def _next_nice(k: int) -> int:
    """The smallest of 1, 2, 5, 10, 20, 50, 100, ... that is greater than ``k``."""
    e = 0
    while True:
        for d in (1, 2, 5):
            if d * 10**e > k:
                return d * 10**e
        e += 1


def check_recording(
    bytes_for: Callable[[int | None], int],
    every: int | None,
    what: str,
    hint: str | None = None,
    reuses_spare: bool = False,
) -> None:
    """Refuse a recording that does not fit: ``bytes_for(every)`` is what keeping every
    ``every``-th sample takes (``every=None``: metrics only). The message names the size, what
    is available and the smallest decimation ``k`` in 1, 2, 5, 10, 20, ... whose recording
    would take at most half of that, unless ``hint`` says what to do instead. With
    ``reuses_spare`` (a single flight of the Rust core) the memory the core keeps from the last
    dropped recording counts as available: that flight reuses it or frees it first."""
    if every is None:
        return
    needed = bytes_for(every)
    if _fits_recent_reading(needed):
        return
    available, source = available_memory()
    if available is None:
        _remember(None)
        return
    # What is left of the reading once this recording is made (the spare is this flight's only).
    _remember(max(0, available - needed))
    if reuses_spare:
        available += _core.spare_recording_bytes()
    if needed <= available:
        return
    if hint is None:
        hint = _decimation_hint(bytes_for, every, available / 2)
    raise ParameterError(
        f"{what} would record {format_bytes(needed)} of arrays, more than the {format_bytes(available)} "
        f"this process can still allocate ({source}); use {hint}"
    )


# The last reading of `available_memory`, when it was taken, under which address-space limit,
# and what is left of it: reading it means about ten files of /proc and /sys, as much work as
# a short flight takes to fly, so a loop of short recorded flights reuses a reading for a
# second while a recording needs at most an eighth of what is left; each recording approved so
# deducts its size (the sum stays within the reading), and a changed RLIMIT_AS reads again.
_RECENT_SECONDS = 1.0
_RECENT_SHARE = 8
_recent: tuple[Callable[[], tuple[int | None, str]], int, float, int] | None = None


def _address_space_limit() -> int:
    if resource is None:  # pragma: no cover - not POSIX
        return -1
    return resource.getrlimit(resource.RLIMIT_AS)[0]


def _remember(available: int | None) -> None:
    global _recent
    if available is None:
        _recent = None
    else:
        _recent = (available_memory, _address_space_limit(), time.monotonic(), available)


def _fits_recent_reading(needed: int) -> bool:
    """Whether a reading of the last second (by the same ``available_memory``, under the same
    address-space limit) leaves room for ``needed`` bytes eight times over; if so, they are
    deducted from it."""
    global _recent
    if _recent is None:
        return False
    reader, limit, when, left = _recent
    fits = (
        reader is available_memory
        and limit == _address_space_limit()
        and time.monotonic() - when < _RECENT_SECONDS
        and needed * _RECENT_SHARE <= left
    )
    if fits:
        _recent = (reader, limit, when, left - needed)
    return fits


def _decimation_hint(bytes_for: Callable[[int | None], int], every: int, budget: float) -> str:
    k = every
    while bytes_for(k) > budget and k < 1 << 40:
        k = _next_nice(k)
    if bytes_for(k) > budget:
        return 'record="metrics" (metrics only)'
    return f'record={k} (every {k}th sample: {format_bytes(bytes_for(k))}) or record="metrics" (metrics only)'
