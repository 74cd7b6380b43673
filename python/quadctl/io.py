"""Writing results to disk: arrays as ``.npz``, metrics as ``.json``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .result import SimResult

__all__ = ["save_arrays", "save_metrics", "load_arrays", "jsonable"]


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


def save_metrics(result: SimResult, path: str | Path) -> Path:
    """Scenario name, controller, backend, status and metrics as JSON."""
    path = Path(path)
    doc = {
        "scenario": result.scenario.name,
        "controller": result.controller,
        "backend": result.backend,
        "status": result.status,
        "t_end": result.t_end,
        "message": result.message,
        "metrics": result.metrics,
    }
    path.write_text(json.dumps(jsonable(doc), indent=2) + "\n")
    return path
