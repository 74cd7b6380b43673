"""Flat tables of results: one scalar column per quantity, for CSV files and pandas.

A flight becomes one row per recorded sample. Its columns, in order: ``t``; every per-sample
array of :class:`~quadctl.result.SimResult` (``state``, ``reference``, ``control`` and any other
``(n, ...)`` array the result carries), one column per component; then every diagnostic. A
component is named by the array's labels where it has them (``x`` ... ``psid`` for ``state``,
``x_r`` ... ``psid_r`` for ``reference``, ``T`` ... ``tau3`` for ``control``, ``f_hat_x``,
``attitude_command_phi``, ``noise_x``, ...), otherwise ``<array>_<column index>``.

An array with no rows while the flight has some (the rotor arrays of a result built without
them) gives no column; one with another number of rows cannot be a column and is refused with
a :class:`~quadctl.ParameterError` naming it, never left out. :func:`array_layout` says where
each array's values are (its dtype, shape and columns), so that :func:`arrays_from_columns`
gives the arrays back bit for bit; a data frame carries it in ``attrs`` with everything else
of the flight (:func:`quadctl.io.result_header`), and :func:`result_from_dataframe` turns the
frame back into the :class:`~quadctl.result.SimResult`.

pandas is optional (``pip install "quadctl[pandas]"``): it is imported by the ``to_dataframe``
methods only, never by ``import quadctl``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ParameterError
from .result import CONTROL_LABELS, STATE_LABELS, SimResult
from .scenario import CHANNELS

if TYPE_CHECKING:  # pandas is optional: imported when a data frame is made
    import pandas

__all__ = [
    "COMPONENT_LABELS",
    "sample_columns",
    "array_layout",
    "arrays_from_columns",
    "result_dataframe",
    "result_from_dataframe",
    "table_dataframe",
    "require_pandas",
]

_EULER = ("phi", "theta", "psi")
COMPONENT_LABELS: dict[str, tuple[str, ...]] = {
    "state": STATE_LABELS,
    "reference": tuple(f"{s}_r" for s in STATE_LABELS),
    "control": CONTROL_LABELS,
    "f_hat": ("f_hat_x", "f_hat_y", "f_hat_z"),
    "eta_r_dd": tuple(f"{e}dd_r" for e in _EULER),
    "attitude_command": ("attitude_command_phi", "attitude_command_theta"),
    "noise": tuple(f"noise_{c}" for c in CHANNELS),
    "rotor_commands": tuple(f"rotor_command_{i}" for i in range(1, 5)),
    "rotor_speeds": tuple(f"rotor_speed_{i}" for i in range(1, 5)),
}
"""Column names of the components of the arrays that have them."""


def _component_names(name: str, width: int) -> tuple[str, ...]:
    labels = COMPONENT_LABELS.get(name)
    if labels is not None and len(labels) == width:
        return labels
    return tuple(f"{name}_{i}" for i in range(width))


def _where(field: str, key: str | None) -> str:
    return f"SimResult.{field}" if key is None else f"SimResult.{field}[{key!r}]"


def _arrays(result: SimResult) -> list[tuple[str, str | None, np.ndarray]]:
    """``(field, diagnostic name or None, array)`` of every array of ``result`` in column order:
    ``t``, the other array fields of the dataclass in their order, then the diagnostics. An
    array quadctl cannot save (not a numpy array of booleans, integers or real floats) is
    refused here, naming it."""
    if not isinstance(result, SimResult):
        raise ParameterError(f"expected a SimResult, got {type(result).__name__}")
    out: list[tuple[str, str | None, np.ndarray]] = [("t", None, result.t)]
    for f in dataclasses.fields(result):
        value = getattr(result, f.name)
        if f.name != "t" and isinstance(value, np.ndarray):
            out.append((f.name, None, value))
    if not isinstance(result.diagnostics, dict):
        raise ParameterError("SimResult.diagnostics must be a dict of numpy arrays", "SimResult.diagnostics")
    out += [("diagnostics", key, value) for key, value in result.diagnostics.items()]
    for field, key, value in out:
        where = _where(field, key)
        if field == "diagnostics" and not isinstance(key, str):
            raise ParameterError(f"{where}: a diagnostic's name must be a string", where)
        if not isinstance(value, np.ndarray):
            raise ParameterError(f"{where} must be a numpy array, got {type(value).__name__}", where)
        if value.dtype.kind not in "biuf":
            raise ParameterError(
                f"{where} has dtype {value.dtype}: quadctl saves arrays of booleans, integers and real floats", where
            )
    if result.t.ndim != 1:
        raise ParameterError(f"SimResult.t must be one-dimensional, got shape {result.t.shape}", "SimResult.t")
    return out


def _column_names(name: str, values: np.ndarray) -> list[str]:
    if values.ndim == 1:
        return [name]
    return list(_component_names(name, math.prod(values.shape[1:])))


def _is_per_sample(values: np.ndarray, n: int) -> bool:
    return values.ndim >= 1 and values.shape[0] == n


def sample_columns(result: SimResult) -> dict[str, np.ndarray]:
    """The per-sample columns of ``result`` (see the module doc), each of length ``len(result.t)``;
    the values are those of the result's arrays (views where possible), not copies rounded.
    An array without rows gives no column; one whose rows are not the samples is refused."""
    n = len(result.t)
    columns: dict[str, np.ndarray] = {}
    for field, key, values in _arrays(result):
        where = _where(field, key)
        if not _is_per_sample(values, n):
            if values.ndim >= 1 and values.shape[0] == 0:
                continue  # no values to tabulate; array_layout keeps its shape
            raise ParameterError(
                f"{where} has shape {values.shape}, but a table has one row per sample ({n}): "
                "it cannot be a column (quadctl.io.save_arrays keeps it)",
                where,
            )
        flat = values.reshape(n, math.prod(values.shape[1:]))
        for column, v in zip(_column_names(key or field, values), flat.T, strict=True):
            if column in columns:
                raise ParameterError(f"{where} gives the column {column!r}, which an earlier array gives too", where)
            columns[column] = v
    return columns


def array_layout(result: SimResult) -> dict[str, Any]:
    """Where each array of ``result`` is in a table, as JSON-able values: ``{field: {"dtype",
    "shape", "columns"}}`` for ``t`` and the other array fields, ``"diagnostics": {name: ...}``
    for the diagnostics. ``dtype`` is numpy's text for it (``"<f8"``, ``"|u1"``), ``shape`` the
    array's, ``columns`` the names of its columns in :func:`sample_columns` (none for an array
    whose rows are not the samples: an empty one, in a table, or any, in a ``.npz``)."""
    n = len(result.t)
    layout: dict[str, Any] = {}
    diagnostics: dict[str, Any] = {}
    for field, key, values in _arrays(result):
        entry = {
            "dtype": values.dtype.str,
            "shape": list(values.shape),
            "columns": _column_names(key or field, values) if _is_per_sample(values, n) else [],
        }
        if key is None:
            layout[field] = entry
        else:
            diagnostics[key] = entry
    layout["diagnostics"] = diagnostics
    return layout


def _array_from(columns: Mapping[str, Any], entry: Any, where: str, used: set[str]) -> np.ndarray:
    try:
        dtype = np.dtype(entry["dtype"])
        shape = tuple(int(x) for x in entry["shape"])
        names = [str(c) for c in entry["columns"]]
    except (KeyError, TypeError, ValueError) as e:
        raise ParameterError(f"{where}: its entry of the array layout is malformed ({e})", where) from None
    if not names:
        if math.prod(shape) != 0:
            raise ParameterError(f"{where}: the table has no column of this array of shape {shape}", where)
        return np.zeros(shape, dtype=dtype)
    if len(shape) == 0 or len(names) != math.prod(shape[1:]):
        raise ParameterError(f"{where}: {len(names)} columns cannot hold an array of shape {shape}", where)
    parts = []
    for name in names:
        if name not in columns:
            raise ParameterError(f"{where}: the table has no column {name!r}", where)
        values = np.asarray(columns[name])
        if values.dtype != dtype:
            raise ParameterError(f"{where}: column {name!r} holds {values.dtype}, the array was {dtype}", where)
        if values.shape != shape[:1]:
            raise ParameterError(f"{where}: column {name!r} has {len(values)} rows, the array had {shape[0]}", where)
        used.add(name)
        parts.append(values)
    if len(shape) == 1:
        return np.array(parts[0], dtype=dtype, copy=True)
    return np.stack(parts, axis=1).reshape(shape)


def arrays_from_columns(columns: Mapping[str, Any], layout: Any, source: str = "table") -> dict[str, Any]:
    """The arrays a table holds, bit for bit as they were: ``{field: array}`` and
    ``"diagnostics": {name: array}``, from ``columns`` (name to 1-d array of the dtype of
    ``layout``) and the :func:`array_layout` saved with them. A column the layout does not
    place, a missing one, or one of another dtype or length is an error naming it."""
    if not isinstance(layout, Mapping) or not isinstance(layout.get("diagnostics"), Mapping):
        raise ParameterError(f"{source}: the array layout must map fields (and 'diagnostics') to their columns")
    used: set[str] = set()
    out: dict[str, Any] = {}
    for field, entry in layout.items():
        if field == "diagnostics":
            out[field] = {k: _array_from(columns, e, f"{source}: {_where(field, k)}", used) for k, e in entry.items()}
        else:
            out[field] = _array_from(columns, entry, f"{source}: {_where(field, None)}", used)
    extra = [name for name in columns if name not in used]
    if extra:
        raise ParameterError(f"{source}: column {extra[0]!r} is none of the result's arrays; drop it first")
    return out


def require_pandas() -> Any:
    """The ``pandas`` module, or an ImportError that says how to install it."""
    try:
        import pandas
    except ImportError as e:
        raise ImportError(
            'to_dataframe() needs pandas, which quadctl does not install by default: pip install "quadctl[pandas]"'
        ) from e
    return pandas


_JSON_ATTRS = ("metrics", "arrays")
"""Entries of a frame's ``attrs`` held as JSON text: pandas deep-copies ``attrs`` into every
frame and column made from the frame, which for a text is one reference, for the nested lists
and dicts a walk through all of them."""


def result_dataframe(result: SimResult) -> pandas.DataFrame:
    """One row per recorded sample, the columns of :func:`sample_columns` with the arrays'
    dtypes; ``attrs`` holds everything else of the flight, the entries of
    :func:`quadctl.io.result_header`: ``format``, ``scenario`` (the name), ``controller``,
    ``backend``, ``status``, ``t_end``, ``message``, ``metrics`` and ``arrays``
    (:func:`array_layout`) as JSON text (``json.loads`` reads them), ``scenario_toml`` (the
    whole scenario). :func:`result_from_dataframe` turns it back into the result."""
    from .io import result_header

    pd = require_pandas()
    header = result_header(result)
    df = pd.DataFrame(sample_columns(result))
    df.attrs.update({k: json.dumps(v, allow_nan=True) if k in _JSON_ATTRS else v for k, v in header.items()})
    return df


def result_from_dataframe(frame: pandas.DataFrame) -> SimResult:
    """The :class:`~quadctl.result.SimResult` a frame of :func:`result_dataframe` holds, every
    array bit for bit and every other field as it was. The frame must still have its
    ``attrs`` and its columns as made (rows, names and dtypes): an added, missing or retyped
    column is an error naming it, as is a frame without the ``attrs``."""
    from .io import result_from_header

    require_pandas()
    attrs = dict(getattr(frame, "attrs", None) or {})
    for key in _JSON_ATTRS:
        if isinstance(attrs.get(key), str):
            try:
                attrs[key] = json.loads(attrs[key])
            except json.JSONDecodeError as e:
                raise ParameterError(f"the data frame's attrs[{key!r}] is not valid JSON ({e})") from None
    if "arrays" not in attrs:
        raise ParameterError(
            "the data frame's attrs have no 'arrays' layout: only a frame of SimResult.to_dataframe() "
            "(its attrs kept) turns back into a result"
        )
    names = [str(c) for c in frame.columns]
    if len(set(names)) != len(names):
        raise ParameterError("the data frame has two columns of the same name")
    columns = {name: frame[c].to_numpy() for name, c in zip(names, frame.columns, strict=True)}
    arrays = arrays_from_columns(columns, attrs["arrays"], "data frame")
    return result_from_header(attrs, arrays, "data frame")


def table_dataframe(table: Mapping[str, np.ndarray]) -> pandas.DataFrame:
    """A table of equal-length columns (a :class:`~quadctl.batch.BatchResult` table) as a data
    frame with the same columns in the same order."""
    pd = require_pandas()
    return pd.DataFrame({k: np.asarray(v) for k, v in table.items()})
