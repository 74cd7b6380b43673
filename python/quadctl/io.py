"""Writing results to disk: arrays as ``.npz``, metrics as ``.json``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .result import SimResult

__all__ = ["save_arrays", "save_metrics", "load_arrays", "jsonable", "recovery_json"]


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
