"""Flight metrics for users: the metrics of a :class:`~quadctl.SimResult` and a table of them.

The metrics themselves (tracking errors, recovery after disturbances, control effort, rotor
feasibility) are defined in ``docs/metrics.md`` and computed by the core while it flies, and in
numpy by :func:`compute_metrics` (from the reference implementation, re-exported here).

>>> m = metrics_of(result)                      # doctest: +SKIP
>>> print(metrics_table([result_a, result_b]))  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..flights.result import SimResult
from ..reference.metrics import (
    AT_LIMIT_TOLERANCE,
    METRIC_KEYS,
    METRIC_UNITS,
    body_moments,
    compute_metrics,
    onsets_of,
    rotor_squared_speeds,
)

__all__ = [
    "AT_LIMIT_TOLERANCE",
    "DEFAULT_TABLE_KEYS",
    "METRIC_KEYS",
    "METRIC_UNITS",
    "body_moments",
    "compute_metrics",
    "metrics_of",
    "metrics_table",
    "onsets_of",
    "rotor_squared_speeds",
]

DEFAULT_TABLE_KEYS: tuple[str, ...] = (
    "pos_rms_total",
    "pos_max_after_transient_total",
    "steady_state_pos_total",
    "steady_state_att_total",
    "final_pos_error",
    "recovery",
    "chattering",
    "rotor_infeasible_share",
)
"""The columns :func:`metrics_table` prints unless told otherwise."""


def metrics_of(result: SimResult, **kw: Any) -> dict[str, Any]:
    """:func:`compute_metrics` over a :class:`~quadctl.SimResult`'s arrays, with the
    vehicle of its scenario and the onsets of its non-zero disturbances (:func:`onsets_of`).
    Keyword arguments (``final_window``, ``recovery_band``, ``transient``) are passed on."""
    if not isinstance(result, SimResult):
        raise ParameterError(f"metrics_of needs a SimResult, got {type(result).__name__}")
    return compute_metrics(
        result.t,
        result.state,
        result.reference,
        result.control,
        result.scenario.params,
        onsets_of(result.scenario),
        **kw,
        actuators=result.scenario.actuators,
        rotor_commands=result.rotor_commands if len(result.rotor_commands) == len(result.t) else None,
    )


# --------------------------------------------------------------------------------------------
# Table
# --------------------------------------------------------------------------------------------


def _fmt_number(v: object) -> str:
    if v is None:
        return "never"
    if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool):
        f = float(v)
        if math.isnan(f):
            return "n/a"
        return f"{f:.4g}"
    return str(v)


def _fmt_value(key: str, v: object) -> str:
    if key == "recovery" and isinstance(v, list):
        if not v:
            return "-"
        parts = []
        for item in v:
            if isinstance(item, Mapping):
                name = item.get("channel") or f"{float(item.get('onset', math.nan)):g}s"
                parts.append(f"{name}:{_fmt_number(item.get('recovery_time'))}")
            else:
                parts.append(_fmt_number(item))
        return " ".join(parts)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt_number(x) for x in v) + "]"
    return _fmt_number(v)


def _rows(results: object) -> list[tuple[str, Mapping[str, Any]]]:
    if isinstance(results, SimResult):
        results = [results]
    if isinstance(results, Mapping):
        if results and all(isinstance(v, Mapping) for v in results.values()):
            return [(str(k), v) for k, v in results.items()]
        return [("", results)]  # a single metrics dict
    if not isinstance(results, Sequence) or isinstance(results, (str, bytes)):
        raise ParameterError("metrics_table needs SimResults or a dict of name -> metrics")
    items = list(results)
    names = [r.controller if isinstance(r, SimResult) else "" for r in items]
    rows: list[tuple[str, Mapping[str, Any]]] = []
    for r, name in zip(items, names, strict=True):
        if not isinstance(r, SimResult):
            raise ParameterError(f"metrics_table: expected a SimResult, got {type(r).__name__}")
        if names.count(name) > 1:
            name = f"{name} ({r.scenario.name}, {r.backend})"
        if not r.completed:
            name = f"{name} [{r.status} at {r.t_end:g} s]"
        rows.append((name, r.metrics if r.metrics else metrics_of(r)))
    return rows


def metrics_table(results: object, keys: Sequence[str] = DEFAULT_TABLE_KEYS) -> str:
    """A plain-text table, one row per result (or per entry of a ``{name: metrics}`` dict),
    one column per key, with the unit in the header.

    A :class:`~quadctl.SimResult` contributes its ``metrics`` when it has them (they are
    computed over the full-rate flight), else :func:`metrics_of` of its arrays. A missing key
    prints as ``-``, a recovery that never happens as ``never``, an undefined value as ``n/a``.
    """
    rows = _rows(results)
    header = ["controller"] + [f"{k} [{METRIC_UNITS[k]}]" if k in METRIC_UNITS else k for k in keys]
    body = [[name] + [_fmt_value(k, m[k]) if k in m else "-" for k in keys] for name, m in rows]
    widths = [max(len(row[i]) for row in [header] + body) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        padded = [c.ljust(wd) if i == 0 else c.rjust(wd) for i, (c, wd) in enumerate(zip(cells, widths, strict=True))]
        return "  ".join(padded).rstrip()

    sep = "  ".join("-" * wd for wd in widths)
    return "\n".join([line(header), sep] + [line(row) for row in body])
