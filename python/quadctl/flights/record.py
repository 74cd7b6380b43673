"""The record of a flight: every array's place in a table, the header that holds the rest,
and the data frame, so that each file format and the frame give a :class:`~quadctl.SimResult`
back bit for bit.

A flight becomes one row per recorded sample. Its columns, in order: ``t``; every per-sample
array of the result (``state``, ``reference``, ``control``, the rotor arrays and any other
``(n, ...)`` array it carries), one column per component; then every diagnostic. A component is
named by :data:`~quadctl.model.labels.COMPONENT_LABELS` where the array has labels (``x`` ...
``psid`` for ``state``, ``x_r`` ... ``psid_r`` for ``reference``, ``T`` ... ``tau3`` for
``control``, ``f_hat_x``, ``attitude_command_phi``, ``noise_x``, ...), otherwise
``<array>_<column index>``.

An array with no rows while the flight has some (the rotor arrays of a result built without
them) gives no column; one with another number of rows cannot be a column and is refused with
a :class:`~quadctl.ParameterError` naming it, never left out. :func:`array_layout` says where
each array's values are (its dtype, shape and columns), so that :func:`arrays_from_columns`
gives the arrays back bit for bit; :func:`result_header` holds everything else (the scenario
as TOML, the controller, status, metrics, the layout), and :func:`result_from_header` makes the
result again. The ``.npz`` and CSV files (:mod:`quadctl.io`) and the data frame
(:func:`result_dataframe`) are each a header and the arrays.

The functions that make a result take its class (``cls``): this module sits below
:mod:`quadctl.flights.result`, whose methods use it.

pandas is optional (``pip install "quadctl[pandas]"``): it is imported by the data-frame
functions only, never by ``import quadctl``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import struct
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..model.labels import COMPONENT_LABELS
from ..model.scenario import Scenario
from ..model.scenario_files import parse_scenario, scenario_to_toml

if TYPE_CHECKING:  # pandas is optional: imported when a data frame is made
    import pandas

__all__ = [
    "FORMAT",
    "sample_columns",
    "array_layout",
    "arrays_from_columns",
    "result_header",
    "result_from_header",
    "result_dataframe",
    "result_from_dataframe",
    "require_pandas",
]

FORMAT = "quadctl-result 1"
"""The ``format`` entry of a result's header: files of another format are not read as results."""

_EXTRA_KEYS = ("format", "arrays", "scenario_toml")  # header entries besides the fields
_BITS = "float64 bits"  # {_BITS: hex}: a float that JSON's NaN would not give back bit for bit
_NAN_BITS = struct.pack(">d", math.nan)


def result_header(result: Any) -> dict[str, Any]:
    """Everything of ``result`` but its arrays' values, as JSON-able values: ``format``
    (:data:`FORMAT`); ``scenario`` (its name); every other field that is not an array
    (``controller``, ``backend``, ``status``, ``t_end``, ``message``, ``metrics``); ``arrays``,
    the dtype, shape and table columns of every array (:func:`array_layout`);
    ``scenario_toml``, the whole scenario (:func:`~quadctl.model.scenario_files.scenario_to_toml`,
    which loads back to an equal one). Floats are floats (NaN and infinities included, as
    Python's ``json`` writes and reads them), except a NaN with its sign bit or a payload set,
    which JSON's ``NaN`` would not give back bit for bit: ``{"float64 bits": "<16 hex digits>"}``.

    A field that cannot be saved is refused naming it: metrics other than numbers, strings,
    ``None``, lists and dicts with string keys (a tuple, a numpy array), a field of a type this
    version does not know, an array that is not booleans, integers or real floats."""
    layout = array_layout(result)  # checks that result is a SimResult and its arrays
    header: dict[str, Any] = {"format": FORMAT}
    toml = ""
    for f in dataclasses.fields(result):
        name, value = f.name, getattr(result, f.name)
        where = f"SimResult.{name}"
        if name == "scenario":
            if not isinstance(value, Scenario):
                raise ParameterError(f"{where} must be a Scenario, got {type(value).__name__}", where)
            header[name] = value.name
            toml = scenario_to_toml(value)
        elif name == "metrics":
            header[name] = _plain(value, where)
        elif name == "diagnostics" or isinstance(value, np.ndarray):
            continue  # in header["arrays"]
        elif isinstance(value, (str, int, float)):
            header[name] = _plain(value, where)
        else:
            raise ParameterError(f"{where}: a value of type {type(value).__name__} cannot be saved", where)
    header["arrays"] = layout
    header["scenario_toml"] = toml
    return header


def _plain(value: Any, where: str) -> Any:
    """A copy of ``value`` made of the types a JSON header keeps exactly, or an error naming
    the entry that is not."""
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        bits = struct.pack(">d", value)
        return {_BITS: bits.hex()} if math.isnan(value) and bits != _NAN_BITS else float(value)
    if isinstance(value, list):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        bad = [k for k in value if not isinstance(k, str)]
        if bad:
            raise ParameterError(f"{where}: the key {bad[0]!r} is not a string and cannot be saved", where)
        if _BITS in value:
            raise ParameterError(f"{where}: the key {_BITS!r} is reserved (it marks a float's bits)", where)
        return {k: _plain(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise ParameterError(
        f"{where}: a value of type {type(value).__name__} cannot be saved (a result's metrics are numbers, strings, "
        "None, lists and dicts with string keys)",
        where,
    )


def _restore(value: Any) -> Any:
    """A copy of a value of :func:`_plain`, its floats given back by their bits."""
    if isinstance(value, list):
        return [_restore(v) for v in value]
    if isinstance(value, dict):
        if list(value) == [_BITS] and isinstance(value[_BITS], str):
            return struct.unpack(">d", bytes.fromhex(value[_BITS]))[0]
        return {k: _restore(v) for k, v in value.items()}
    return value


def result_from_header(cls: type, header: Mapping[str, Any], arrays: Mapping[str, Any], source: str) -> Any:
    """The :class:`~quadctl.SimResult` of a :func:`result_header` and its arrays
    (``{field: array}``, ``"diagnostics": {name: array}``); ``source`` names the file or frame
    in errors. An entry missing, or one this version does not know, is an error naming it."""
    if header.get("format") != FORMAT:
        raise ParameterError(f"{source}: not a quadctl result (format {header.get('format')!r}, expected {FORMAT!r})")
    fields = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in header if k not in fields and k not in _EXTRA_KEYS]
    if unknown:
        raise ParameterError(f"{source}: the entry {unknown[0]!r} is no field of a SimResult of this quadctl")
    values: dict[str, Any] = {}
    for name in fields:
        if name in arrays:
            values[name] = arrays[name]
            continue
        key = "scenario_toml" if name == "scenario" else name
        if key not in header:
            raise ParameterError(f"{source}: no {key!r} entry for SimResult.{name}", f"SimResult.{name}")
        values[name] = _restore(header[key])
    values["scenario"] = parse_scenario(values["scenario"], f"{source} (scenario_toml)")
    if values["scenario"].name != header.get("scenario"):
        raise ParameterError(
            f"{source}: the scenario is named {header.get('scenario')!r} but its TOML names {values['scenario'].name!r}"
        )
    return cls(**values)


def _component_names(name: str, width: int) -> tuple[str, ...]:
    labels = COMPONENT_LABELS.get(name)
    if labels is not None and len(labels) == width:
        return labels
    return tuple(f"{name}_{i}" for i in range(width))


def _where(field: str, key: str | None) -> str:
    return f"SimResult.{field}" if key is None else f"SimResult.{field}[{key!r}]"


def _arrays(result: Any) -> list[tuple[str, str | None, np.ndarray]]:
    """``(field, diagnostic name or None, array)`` of every array of ``result`` in column order:
    ``t``, the other array fields of the dataclass in their order, then the diagnostics. An
    array quadctl cannot save (not a numpy array of booleans, integers or real floats) is
    refused here, naming it."""
    if not dataclasses.is_dataclass(result) or not hasattr(result, "diagnostics"):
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


def sample_columns(result: Any) -> dict[str, np.ndarray]:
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


def array_layout(result: Any) -> dict[str, Any]:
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


def result_dataframe(result: Any) -> pandas.DataFrame:
    """One row per recorded sample, the columns of :func:`sample_columns` with the arrays'
    dtypes; ``attrs`` holds everything else of the flight, the entries of
    :func:`result_header`: ``format``, ``scenario`` (the name), ``controller``,
    ``backend``, ``status``, ``t_end``, ``message``, ``metrics`` and ``arrays``
    (:func:`array_layout`) as JSON text (``json.loads`` reads them), ``scenario_toml`` (the
    whole scenario). :func:`result_from_dataframe` turns it back into the result."""
    pd = require_pandas()
    header = result_header(result)
    df = pd.DataFrame(sample_columns(result))
    df.attrs.update({k: json.dumps(v, allow_nan=True) if k in _JSON_ATTRS else v for k, v in header.items()})
    return df


def result_from_dataframe(cls: type, frame: pandas.DataFrame) -> Any:
    """The :class:`~quadctl.SimResult` a frame of :func:`result_dataframe` holds, every
    array bit for bit and every other field as it was. The frame must still have its
    ``attrs`` and its columns as made (rows, names and dtypes): an added, missing or retyped
    column is an error naming it, as is a frame without the ``attrs``."""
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
    return result_from_header(cls, attrs, arrays, "data frame")
