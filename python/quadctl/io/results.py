"""Writing results to disk: arrays as ``.npz``, metrics as ``.json``, samples as ``.csv``."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..flights.result import SimResult, sample_columns

__all__ = ["save_arrays", "save_metrics", "load_arrays", "save_csv", "load_csv", "jsonable", "recovery_json"]


def save_arrays(result: SimResult, path: str | Path) -> Path:
    """All arrays of ``result`` (t, state, reference, control and the diagnostics) in one ``.npz``."""
    path = Path(path)
    arrays = {"t": result.t, "state": result.state, "reference": result.reference, "control": result.control}
    arrays.update({f"diag_{k}": v for k, v in result.diagnostics.items()})
    np.savez_compressed(path, **arrays)
    return path


def load_arrays(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(Path(path)) as data:
        return {k: data[k] for k in data.files}


def save_csv(result: SimResult, path: str | Path) -> Path:
    """One row per recorded sample, one column per component (:func:`quadctl.io.sample_columns`:
    ``t, x, ..., psid, x_r, ..., psid_r, T, tau1, tau2, tau3,`` then the diagnostics), a header
    row of the column names. Floats are written as ``repr`` gives them (the shortest text that
    reads back to the same double; ``nan``, ``inf``), integers as integers, so the file reads
    back to the arrays exactly."""
    path = Path(path)
    columns = sample_columns(result)
    text = [_csv_texts(v) for v in columns.values()]
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        writer.writerows(zip(*text, strict=True))
    return path


def _csv_texts(values: np.ndarray) -> list[str]:
    if np.issubdtype(values.dtype, np.integer) or values.dtype == np.bool_:
        return [str(int(v)) for v in values.tolist()]
    return [repr(float(v)) for v in values.tolist()]


def load_csv(path: str | Path) -> dict[str, np.ndarray]:
    """A file written by :func:`save_csv` as ``{column: float64 array}``."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    values = np.array([[float(x) for x in row] for row in body], dtype=np.float64).reshape(len(body), len(header))
    return {name: values[:, i].copy() for i, name in enumerate(header)}


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars/arrays turned into lists and floats, NaN/inf into None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def recovery_json(entries: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The ``recovery`` metric for JSON, where NaN and None would both become ``null``: each
    entry gets ``"outcome"``: ``"recovered"`` (``recovery_time`` in s), ``"never"`` (not back in
    the band before the next onset or the end) or ``"not measured"`` (the flight ended before
    the onset); ``recovery_time`` is ``null`` unless recovered."""
    out = []
    for entry in entries:
        r = entry["recovery_time"]
        if r is None:
            outcome = "never"
        elif math.isnan(r):
            outcome = "not measured"
        else:
            outcome = "recovered"
        out.append({**entry, "recovery_time": r if outcome == "recovered" else None, "outcome": outcome})
    return out


def save_metrics(result: SimResult, path: str | Path) -> Path:
    """Scenario name, controller, backend, status and metrics as JSON (NaN and infinities as
    ``null``; the recovery entries say which of "never" and "not measured" a ``null`` is, see
    :func:`recovery_json`)."""
    path = Path(path)
    metrics = dict(result.metrics)
    if "recovery" in metrics:
        metrics["recovery"] = recovery_json(metrics["recovery"])
    doc = {
        "scenario": result.scenario.name,
        "controller": result.controller,
        "backend": result.backend,
        "status": result.status,
        "t_end": result.t_end,
        "message": result.message,
        "metrics": metrics,
    }
    path.write_text(json.dumps(jsonable(doc), indent=2) + "\n")
    return path
