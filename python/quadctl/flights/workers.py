"""How many threads a run of many flights may use: the rule shared by batches and sweeps
(:func:`quadctl.batch.simulate`) and the vector environment (:class:`quadctl.gym.QuadVecEnv`)."""

from __future__ import annotations

import os
import warnings

import numpy as np

from .. import _core
from ..errors import ParameterError

MAX_WORKERS: int = _core.MAX_WORKERS
"""Most workers a run may ask for; more is refused (it is no machine's count of cores)."""


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system says, else all)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def resolve_workers(workers: int | None, stacklevel: int = 3) -> int:
    """``workers`` threads (and processes, for Python controllers): all usable cores for
    ``None``; more than the cores is capped to them with a warning (a worker more than a core
    only waits, and each costs a thread or a process); more than :data:`MAX_WORKERS`, fewer
    than 1 or not an integer is refused, naming ``workers``."""
    cores = usable_cores()
    if workers is None:
        return cores
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or not 1 <= workers <= MAX_WORKERS:
        raise ParameterError(f"workers must be an integer in [1, {MAX_WORKERS}] or None, got {workers!r}", "workers")
    if workers > cores:
        warnings.warn(
            f"workers={workers} is more than the {cores} cores this process may use; flying on {cores}",
            stacklevel=stacklevel,
        )
        return cores
    return int(workers)
