"""Many flights at once: batches of scenarios and Monte Carlo sweeps, flown by the Rust core on
all cores with the GIL released.

Results are bit-identical whatever the number of workers or the chunking: every flight is
independent and every Monte Carlo run draws its parameters from a generator seeded by the base
seed and the run's index alone, so any run can be re-flown on its own (:func:`run_scenario`).

A run whose draw the scenario rejects (a negative mass) becomes a row with status
``"invalid"`` and the reason; the sweep goes on. Ctrl-C stops a batch within about 0.1 s with
``KeyboardInterrupt``; a sweep with ``out_dir`` keeps its finished chunks, and the folder's
``manifest.json`` makes sure that only a call with the same settings resumes from them.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import csv
import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _core
from ..errors import ParameterError
from ..flights.memory import (
    STATE_BYTES_PER_SAMPLE,
    bytes_per_flight,
    check_recording,
    check_rows,
    record_every,
    recorded_bytes,
)
from ..flights.python_controllers import (
    check_any_controller,
    controller_label,
    describe_controller,
    fly_mixed,
    is_python_controller,
    python_pool,
)
from ..flights.record import require_pandas
from ..flights.result import SimResult, result_from_core
from ..flights.workers import resolve_workers
from ..model.config import flight_config, scenario_gains_config
from ..model.labels import CHANNELS, STATE_LABELS
from ..model.params import Gains
from ..model.scenario import Scenario
from .sweep_folder import MANIFEST, SweepFolder

__all__ = [
    "BatchResult",
    "simulate",
    "monte_carlo",
    "run_scenario",
    "metrics_row",
    "bytes_per_flight",
    "scenario_hash",
    "InvalidDraw",
    "STATE_BYTES_PER_SAMPLE",
    "MANIFEST",
]


class InvalidDraw(ParameterError):
    """A drawn parameter value that the scenario rejects; in a sweep, that run's row fails."""


_AXES = ("x", "y", "z")
_CONTROLS = ("T", "tau1", "tau2", "tau3")
_ROTORS = ("1", "2", "3", "4")
_VECTOR_LABELS = {
    "control_effort": _CONTROLS,
    "chattering": _CONTROLS,
    "rotor_at_min_share": _ROTORS,
    "rotor_at_max_share": _ROTORS,
}


def metrics_row(metrics: Mapping[str, Any]) -> dict[str, float]:
    """A flight's metrics as flat scalar columns: vectors become ``name_x`` (per axis) or
    ``name_T``... (per control input), ``name_1``... (per rotor), recovery times ``recovery_<channel>`` (inf: never
    recovered, NaN: no such disturbance)."""
    row: dict[str, float] = {}
    for key, value in metrics.items():
        if key == "recovery":
            rec = {x["channel"]: x["recovery_time"] for x in value}
            for c in CHANNELS:
                v = rec.get(c, math.nan)
                row[f"recovery_{c}"] = math.inf if v is None else float(v)
        elif isinstance(value, (list, tuple)):
            labels = _VECTOR_LABELS.get(key, _AXES)
            for label, v in zip(labels, value, strict=True):
                row[f"{key}_{label}"] = float(v)
        else:
            row[key] = float(value)
    return row


@dataclass
class BatchResult:
    """The flights of a batch: ``table`` holds one row per flight (columns as numpy arrays:
    ``index``, ``controller``, ``status``, ``t_end``, ``message``, every metric flattened by
    :func:`metrics_row`, and for a Monte Carlo sweep the sampled parameters); ``results`` the
    :class:`SimResult` of each flight unless only metrics were recorded."""

    table: dict[str, np.ndarray]
    results: list[SimResult] | None = None
    parameters: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.table["index"])

    @property
    def failed(self) -> np.ndarray:
        """Indices of the runs that did not complete (diverged, faulted, invalid or error)."""
        return self.table["index"][self.table["status"] != "completed"]

    def column(self, name: str) -> np.ndarray:
        if name not in self.table:
            raise ParameterError(f"no column {name!r}; columns: {', '.join(self.table)}")
        return self.table[name]

    def stacked(self, name: str) -> np.ndarray:
        """``(runs, samples, ...)`` stack of one array of every flight (``t``, ``state``,
        ``reference``, ``control``, or a diagnostic); flights must have been recorded and be of
        equal length."""
        if self.results is None:
            raise ParameterError("stacked() needs recorded flights; this batch kept metrics only")
        arrays = [getattr(r, name) if hasattr(r, name) else r.diagnostics[name] for r in self.results]
        if len({a.shape for a in arrays}) != 1:
            raise ParameterError(f"flights have different lengths; cannot stack {name!r}")
        return np.stack(arrays)

    def to_dataframe(self) -> Any:
        """``table`` as a ``pandas.DataFrame``: one row per flight, the same columns in the same
        order. Needs pandas (``pip install "quadctl[pandas]"``)."""
        pd = require_pandas()
        return pd.DataFrame({k: np.asarray(v) for k, v in self.table.items()})

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """The table as CSV (the ``csv`` module's quoting; floats in full precision, ``inf``
        for a recovery never reached, ``nan`` for not measured)."""
        path = Path(path)
        cols = list(self.table)
        with path.open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(cols)
            for i in range(len(self)):
                writer.writerow([_csv_value(self.table[c][i]) for c in cols])
        return path


def _csv_value(v: object) -> object:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, np.integer):
        return int(v)
    return v


_EMPTY_TABLE = {"index": np.int64, "controller": object, "status": object, "t_end": np.float64, "message": object}
"""The columns every batch has, even one of no flights."""


def _table(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    if not rows:
        return {k: np.zeros(0, dtype=dtype) for k, dtype in _EMPTY_TABLE.items()}
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    table = {}
    for k in keys:
        values = [r.get(k, math.nan) for r in rows]
        kind = object if any(isinstance(v, str) for v in values) else None
        table[k] = np.array(values, dtype=kind) if kind else np.array(values, dtype=np.float64)
    if "index" in table:
        table["index"] = table["index"].astype(np.int64)
    return table


def _default_workers(workers: int | None) -> int:
    """The batch's threads by the shared rule (:func:`quadctl.flights.workers.resolve_workers`)."""
    return resolve_workers(workers, stacklevel=4)


def _fly_chunk(
    scenarios: Sequence[Scenario], controllers: Sequence[Any], every: int | None, workers: int, pool: Any = None
) -> list[dict[str, Any]]:
    if not all(isinstance(c, str) for c in controllers):  # Python controllers (docs/own-controller.md)
        return fly_mixed(scenarios, controllers, every, workers, pool)
    jobs = [(flight_config(s), scenario_gains_config(s, c), c) for s, c in zip(scenarios, controllers, strict=True)]
    return _core.simulate_batch(jobs, every, workers)


def _row(index: int, controller: Any, raw: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {
        "index": index,
        "controller": _label(controller),
        "status": raw["status"],
        "t_end": float(raw["t_end"]),
        "message": raw["message"],
    }
    row.update(metrics_row(raw.get("metrics", {})))
    return row


def _progress_bar(total: int, enabled: bool | None):
    if enabled is None:
        enabled = total >= 200
    if not enabled:
        return None
    from tqdm import tqdm  # a bar's worth of import time, paid by the sweeps that show one

    return tqdm(total=total, unit="flight", desc="quadctl", smoothing=0.1)


def _label(controller: Any) -> str:
    if isinstance(controller, str):
        return controller
    return controller_label(controller)


def _check_controllers(controller: Any, n: int) -> list[Any]:
    """One checked controller per flight: built-in names, Python controllers or factories."""
    if isinstance(controller, str) or is_python_controller(controller):
        return [check_any_controller(controller)] * n
    controllers = [check_any_controller(c) for c in controller]
    if len(controllers) != n:
        raise ParameterError(f"controller: {len(controllers)} names for {n} scenarios")
    return controllers


def _pool(controllers: Sequence[Any], workers: int, flights: int) -> Any:
    """Worker processes for the Python controllers among ``controllers`` (a null context without)."""
    if all(isinstance(c, str) for c in controllers):
        return contextlib.nullcontext()
    return python_pool(controllers, workers, flights)


def simulate(
    scenarios: Iterable[Scenario],
    controller: str | Sequence[str] | Any = "rbfnn-intsmc",
    workers: int | None = None,
    record: str | int = "metrics",
    progress: bool | None = None,
    chunk_size: int = 256,
) -> BatchResult:
    """Fly every scenario (with ``controller``, or one controller per scenario) on ``workers``
    threads (default: all cores). ``record`` as for :func:`quadctl.simulate`; the default keeps
    metrics only. A progress bar shows for batches of 200 flights or more (``progress=``
    forces it on or off). A flight that diverges or fails is reported in its row.

    ``controller`` may also be a controller written in Python, or a factory of one
    (docs/own-controller.md), or a list mixing them with names: the Python controllers fly in
    ``workers`` worker processes (each flight is independent, so the results are bit-identical
    to a single-process run), the built-in ones on ``workers`` threads."""
    scenarios = list(scenarios)
    for i, s in enumerate(scenarios):
        if not isinstance(s, Scenario):
            raise ParameterError(f"scenarios[{i}] must be a quadctl.Scenario, got {type(s).__name__}")
    controllers = _check_controllers(controller, len(scenarios))
    every = record_every(record)
    workers = _default_workers(workers)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParameterError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    steps = [s.steps for s in scenarios]
    check_rows(len(scenarios), f"batch.simulate of {len(scenarios):,} flights")
    check_recording(
        lambda k: sum(recorded_bytes(n, k) for n in steps), every, f"batch.simulate of {len(scenarios)} flights"
    )
    bar = _progress_bar(len(scenarios), progress)
    rows, results = [], [] if every is not None else None
    try:
        with _pool(controllers, workers, len(scenarios)) as pool:
            for start in range(0, len(scenarios), chunk_size):
                part = slice(start, start + chunk_size)
                raws = _fly_chunk(scenarios[part], controllers[part], every, workers, pool)
                for j, raw in enumerate(raws):
                    i = start + j
                    rows.append(_row(i, controllers[i], raw))
                    if results is not None:
                        results.append(_result(scenarios[i], controllers[i], raw))
                if bar is not None:
                    bar.update(len(raws))
    finally:
        if bar is not None:
            bar.close()
    return BatchResult(table=_table(rows), results=results)


def _result(scenario: Scenario, controller: Any, raw: dict[str, Any]) -> SimResult:
    if "metrics" not in raw:  # a flight that gave no output ("error", "invalid", "failed")
        raw = dict(raw, metrics={})
    return result_from_core(scenario, _label(controller), raw)


# --- Monte Carlo -------------------------------------------------------------------------


if TYPE_CHECKING:  # an alias for annotations; at run time it would import numpy.random
    Distribution = tuple | Callable[[np.random.Generator], float]


def _draw(name: str, spec: Any, rng: np.random.Generator) -> float:
    """One value of the distribution ``spec`` for parameter ``name``."""
    if callable(spec):
        return float(spec(rng))
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return float(spec)
    if not isinstance(spec, (tuple, list)) or not spec or not isinstance(spec[0], str):
        raise ParameterError(
            f"vary[{name!r}] must be a number, a callable(rng), or a tuple like ('uniform', lo, hi), "
            f"('normal', mean, sd), ('lognormal', mean, sigma), ('choice', [values]), got {spec!r}"
        )
    kind, *args = spec
    try:
        if kind == "uniform":
            lo, hi = (float(a) for a in args)
            return float(rng.uniform(lo, hi))
        if kind == "normal":
            mean, sd = (float(a) for a in args)
            return float(rng.normal(mean, sd))
        if kind == "lognormal":
            mean, sigma = (float(a) for a in args)
            return float(rng.lognormal(mean, sigma))
        if kind == "choice":
            (values,) = args
            return float(values[int(rng.integers(len(values)))])
    except (TypeError, ValueError, OverflowError, KeyError, IndexError) as e:
        raise ParameterError(
            f"vary[{name!r}]: bad arguments for {kind!r}: {args!r} ({type(e).__name__}: {e})"
        ) from None
    raise ParameterError(f"vary[{name!r}]: unknown distribution {kind!r}; use uniform, normal, lognormal or choice")


def _rebuilt(name: str, value: float, make: Callable[[], Scenario]) -> Scenario:
    """``make()``, with the scenario's rejection of the drawn ``value`` as an :class:`InvalidDraw`."""
    try:
        return make()
    except ParameterError as e:
        raise InvalidDraw(f"{name} = {value!r}: {e}") from None


def _apply(s: Scenario, name: str, value: float) -> Scenario:
    """``s`` with the parameter ``name`` (``params.m``, ``gains.kv``, ``disturbances.magnitude.x``,
    ``disturbances.onset.phi``, ``noise.sd.z``, ``initial_state.z``...) set to ``value``.

    An unknown name raises :class:`ParameterError`; a value the scenario rejects
    :class:`InvalidDraw` (a subclass)."""
    head, _, rest = name.partition(".")
    if head in ("params", "gains") and rest:
        owner = type(s.params) if head == "params" else Gains  # a GainRule changes fields of Gains
        fields = {f.name for f in dataclasses.fields(owner)}
        if rest not in fields:
            raise ParameterError(f"{owner.__name__} has no field {rest!r}; fields: {', '.join(sorted(fields))}")
        return _rebuilt(name, value, lambda: s.replace(**{head: {rest: value}}))
    if head == "disturbances" and rest:
        what, _, channel = rest.partition(".")
        if what in ("magnitude", "onset"):
            values = list(getattr(s.disturbances, what))
            idx = range(6) if not channel else [_channel(name, channel)]
            for c in idx:
                values[c] = value
            return _rebuilt(
                name, value, lambda: s.replace(disturbances=replace(s.disturbances, **{what: tuple(values)}))
            )
    if head == "noise" and rest.startswith("sd"):
        if s.noise is None:
            raise ParameterError(f"vary[{name!r}]: the scenario has no noise")
        _, _, channel = rest.partition(".")
        sd = list(s.noise.sd)
        for c in range(6) if not channel else [_channel(name, channel)]:
            sd[c] = value
        return _rebuilt(name, value, lambda: s.replace(noise=replace(s.noise, sd=tuple(sd))))
    if head == "initial_state" and rest in STATE_LABELS:
        s0 = list(s.initial_state)
        s0[STATE_LABELS.index(rest)] = value
        return _rebuilt(name, value, lambda: s.replace(initial_state=tuple(s0)))
    if head == "duration" and not rest:
        return _rebuilt(name, value, lambda: s.replace(duration=value))
    raise ParameterError(
        f"vary: unknown parameter {name!r}; use params.<field>, gains.<field>, "
        "disturbances.magnitude[.<channel>], disturbances.onset[.<channel>], noise.sd[.<channel>], "
        "initial_state.<state>, duration"
    )


def _channel(name: str, channel: str) -> int:
    if channel not in CHANNELS:
        raise ParameterError(f"vary[{name!r}]: unknown channel {channel!r}; channels are {', '.join(CHANNELS)}")
    return CHANNELS.index(channel)


def _check_run(index: object, seed: object) -> None:
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ParameterError(f"index must be an integer >= 0, got {index!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise ParameterError(f"seed must be an integer in [0, 2^63), got {seed!r}")


def _draws(vary: Mapping[str, Any] | None, seed: int, index: int) -> dict[str, float]:
    """The parameter values of run ``index``, drawn from ``default_rng([seed, index])`` in the
    sorted order of ``vary``'s names."""
    rng = np.random.default_rng([int(seed), int(index)])
    return {name: _draw(name, vary[name], rng) for name in sorted(vary or {})}  # type: ignore[index]


def _scenario_of_run(scenario: Scenario, draws: Mapping[str, float], seed: int, index: int) -> Scenario:
    s = scenario
    for name, value in draws.items():
        s = _apply(s, name, value)
    if s.noise is not None:
        s = s.replace(noise=replace(s.noise, seed=_core.derive_seed(int(seed), int(index))))
    return s


def _check_vary(scenario: Scenario, vary: Mapping[str, Any], seed: int) -> None:
    """Raise for what would fail every run (an unknown name, distribution or channel); a
    rejected value fails only its run, so each name is tried alone on the base scenario."""
    for name, value in _draws(vary, seed, 0).items():
        try:
            _apply(scenario, name, value)
        except InvalidDraw:
            pass


def run_scenario(scenario: Scenario, index: int, vary: Mapping[str, Any] | None = None, seed: int = 0) -> Scenario:
    """The scenario of run ``index`` of ``monte_carlo(scenario, n, vary, seed)``: its parameters
    are drawn from ``numpy.random.default_rng([seed, index])`` in the sorted order of ``vary``'s
    names, and, if the scenario has noise, its noise seed is ``derive_seed(seed, index)``. A
    drawn value the scenario rejects raises :class:`InvalidDraw` (a ``ParameterError``)."""
    _check_run(index, seed)
    return _scenario_of_run(scenario, _draws(vary, seed, index), seed, index)


def _mc_chunk(
    scenario: Scenario,
    vary: Mapping[str, Any],
    seed: int,
    indices: Sequence[int],
    controller: Any,
    every: int | None,
    workers: int,
    pool: Any = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Fly runs ``indices`` of a sweep; returns their table rows and raw outputs. A run whose
    draw the scenario rejects is not flown: its row has status ``"invalid"`` and the reason. A
    module-level function so that executors in other processes (Dask) can run it."""
    draws = [_draws(vary, seed, i) for i in indices]
    raws: list[dict[str, Any] | None] = []
    flown: list[tuple[Scenario, int]] = []
    for i, d in zip(indices, draws, strict=True):
        try:
            flown.append((_scenario_of_run(scenario, d, seed, i), len(raws)))
            raws.append(None)
        except InvalidDraw as e:
            raws.append({"status": "invalid", "t_end": math.nan, "message": str(e)})
    if flown:
        outputs = _fly_chunk([s for s, _ in flown], [controller] * len(flown), every, workers, pool)
        for (_, slot), raw in zip(flown, outputs, strict=True):
            raws[slot] = raw
    rows = []
    for i, d, raw in zip(indices, draws, raws, strict=True):
        assert raw is not None
        row = _row(i, controller, raw)
        row.update(d)
        if scenario.noise is not None:
            row["noise_seed"] = float(_core.derive_seed(int(seed), int(i)))
        rows.append(row)
    return rows, raws  # type: ignore[return-value]


def scenario_hash(scenario: Scenario, controller: str = "rbfnn-intsmc") -> str:
    """SHA-256 of what the core flies for ``scenario`` with ``controller`` (its flight
    configuration and the gains ``scenario.gains_for(controller)`` as canonical JSON; the name
    and description do not count)."""
    doc = {"flight": flight_config(scenario), "gains": scenario_gains_config(scenario, controller)}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _describe_spec(spec: Any) -> Any:
    """A distribution as JSON: tuples as lists; a callable by its qualified name (its code is
    not compared)."""
    if callable(spec):
        return f"callable {getattr(spec, '__module__', '?')}.{getattr(spec, '__qualname__', repr(spec))}"
    if isinstance(spec, (tuple, list)):
        return [_describe_spec(x) for x in spec]
    if isinstance(spec, (np.integer, np.floating)):
        return spec.item()
    return spec


def _manifest(
    scenario: Scenario, vary: Mapping[str, Any], seed: int, controller: Any, chunk_size: int, record: str | int
) -> dict[str, Any]:
    doc = {
        "quadctl_version": _core.__version__,
        # A Python controller flies none of the scenario's gains: the default's stand for them.
        "scenario_sha256": scenario_hash(scenario, controller if isinstance(controller, str) else "rbfnn-intsmc"),
        "vary": {name: _describe_spec(vary[name]) for name in sorted(vary)},
        "seed": int(seed),
        "controller": describe_controller(controller),
        "chunk_size": int(chunk_size),
        "record": record if isinstance(record, str) else int(record),
    }
    return json.loads(json.dumps(doc))  # the form it has once read back


def monte_carlo(
    scenario: Scenario,
    n: int,
    vary: Mapping[str, Any] | None = None,
    seed: int = 0,
    workers: int | None = None,
    executor: concurrent.futures.Executor | None = None,
    controller: Any = "rbfnn-intsmc",
    record: str | int = "metrics",
    out_dir: str | os.PathLike[str] | None = None,
    chunk_size: int = 256,
    progress: bool | None = None,
) -> BatchResult:
    """``n`` flights of ``scenario`` with parameters drawn from ``vary`` (see :func:`run_scenario`).

    ``vary`` maps parameter names to distributions: ``{"params.m": ("uniform", 0.6, 0.9),
    "params.ixx": ("normal", 0.004, 4e-4), "disturbances.onset.x": ("uniform", 3, 7),
    "gains.kv": ("choice", [10, 15, 20])}`` (a callable ``f(rng)`` or a constant also work).
    An unknown name or distribution raises before anything flies; a drawn value the scenario
    rejects makes that run's row ``"invalid"`` (with the reason) and the sweep goes on.
    Flights run in chunks of ``chunk_size`` on ``workers`` threads, or, with ``executor`` (any
    ``concurrent.futures.Executor``, e.g. ``dask.distributed.Client(...).get_executor()``), one
    chunk per task on the executor's workers. With ``out_dir``, each finished chunk's rows are
    written there as they arrive (``chunk_<start>.json``) and chunks already on disk are not
    flown again, so an interrupted sweep resumes; ``out_dir/manifest.json`` records the
    settings (scenario content hash, ``vary``, ``seed``, ``controller``, ``chunk_size``,
    ``record``, quadctl version) and a call with other settings is refused with a message
    naming what differs (``n`` may change: a larger ``n`` extends the sweep). Metrics-only
    results (the default) can always be resumed; recorded trajectories are kept only for chunks
    flown in this call. Ctrl-C raises ``KeyboardInterrupt`` within about 0.1 s (the finished
    chunks stay on disk).

    ``controller`` may be a controller written in Python or a factory of one
    (docs/own-controller.md): its flights run in ``workers`` worker processes, or as the
    executor's tasks, and the manifest names it by its module and qualified name.
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be a quadctl.Scenario, got {type(scenario).__name__}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f"n must be an integer >= 1, got {n!r}")
    vary = dict(vary or {})
    controller = check_any_controller(controller)
    every = record_every(record)
    _check_run(0, seed)
    _check_vary(scenario, vary, seed)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParameterError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    workers = _default_workers(workers)
    steps = scenario.steps
    check_rows(int(n), f"monte_carlo of {int(n):,} flights")
    check_recording(lambda k: int(n) * recorded_bytes(steps, k), every, f"monte_carlo of {int(n)} flights")
    if out_dir is not None and (not isinstance(out_dir, (str, os.PathLike)) or not os.fspath(out_dir)):
        raise ParameterError(f"out_dir must name a folder (a non-empty path), got {out_dir!r}", "out_dir")
    settings = _manifest(scenario, vary, seed, controller, chunk_size, record)
    with contextlib.ExitStack() as stack:
        folder = None if out_dir is None else stack.enter_context(SweepFolder(Path(out_dir), settings))
        return _sweep(scenario, int(n), vary, seed, workers, executor, controller, every, folder, chunk_size, progress)


def _sweep(
    scenario: Scenario,
    n: int,
    vary: dict[str, Any],
    seed: int,
    workers: int,
    executor: concurrent.futures.Executor | None,
    controller: Any,
    every: int | None,
    folder: SweepFolder | None,
    chunk_size: int,
    progress: bool | None,
) -> BatchResult:
    """:func:`monte_carlo` once its arguments are checked and its folder (if any) is held."""
    starts = list(range(0, n, chunk_size))

    def indices(start: int) -> list[int]:
        return list(range(start, min(start + chunk_size, n)))

    chunk_rows: dict[int, list[dict[str, Any]]] = {}
    chunk_results: dict[int, list[SimResult]] = {}
    todo = []
    for start in starts:
        rows = folder.load_chunk(start) if folder is not None else None
        # The last chunk of a shorter sweep holds fewer runs: fly it again, complete.
        if rows is not None and [int(r["index"]) for r in rows] == indices(start):
            chunk_rows[start] = rows
        else:
            todo.append(start)
    bar = _progress_bar(n, progress)
    if bar is not None:
        bar.update(sum(len(r) for r in chunk_rows.values()))

    def finished(start: int, rows: list[dict[str, Any]], raws: list[dict[str, Any]]) -> None:
        chunk_rows[start] = rows
        if folder is not None:
            folder.save_chunk(start, rows)
        if every is not None:
            chunk_results[start] = [
                _result(_run_or_base(scenario, i, vary, seed), controller, raw)
                for i, raw in zip(indices(start), raws, strict=True)
            ]
        if bar is not None:
            bar.update(len(rows))

    try:
        if executor is None:
            with _pool([controller], workers, n) as pool:
                for start in todo:
                    finished(start, *_mc_chunk(scenario, vary, seed, indices(start), controller, every, workers, pool))
        else:
            futures = {
                executor.submit(_mc_chunk, scenario, vary, seed, indices(start), controller, every, 1): start
                for start in todo
            }
            try:
                for fut in concurrent.futures.as_completed(futures):
                    finished(futures[fut], *fut.result())
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise
    finally:
        if bar is not None:
            bar.close()
    rows = [row for start in starts for row in chunk_rows[start]]
    results = None
    if every is not None and len(chunk_results) == len(starts):
        results = [r for start in starts for r in chunk_results[start]]
    return BatchResult(table=_table(rows), results=results, parameters=sorted(vary))


def _run_or_base(scenario: Scenario, index: int, vary: Mapping[str, Any], seed: int) -> Scenario:
    """The scenario of a run, or the base scenario for a run whose draw was invalid (its
    :class:`SimResult` then has no samples and status ``"invalid"``)."""
    try:
        return run_scenario(scenario, index, vary, seed)
    except InvalidDraw:
        return scenario
