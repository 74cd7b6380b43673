"""Writing results to disk: arrays as ``.npz``, metrics as ``.json``, samples as ``.csv``.

A ``.npz`` (:func:`save_arrays`) and a ``.csv`` (:func:`save_csv`) each hold the whole flight:
every array of the :class:`~quadctl.SimResult` (diagnostics and rotor arrays included)
and, in a header, everything else (:func:`~quadctl.flights.record.result_header`: the scenario, controller, backend,
status, ``t_end``, message and metrics). :func:`load_result` reads either back to a result
equal to the one saved, bit for bit. What a format cannot hold is refused with a
:class:`~quadctl.ParameterError` naming the field, never left out.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..flights.record import (
    FORMAT,
    arrays_from_columns,
    result_from_header,
    result_header,
    sample_columns,
)
from ..flights.result import SimResult

__all__ = [
    "FORMAT",
    "save_arrays",
    "save_metrics",
    "load_arrays",
    "save_csv",
    "load_csv",
    "load_result",
    "result_header",
    "result_from_header",
    "jsonable",
    "recovery_json",
]

_HEADER_KEY = "quadctl_header"  # the .npz entry holding the header, as JSON text


def _npz_name(field: str, key: str | None) -> str:
    return field if key is None else f"diag_{key}"


def save_arrays(result: SimResult, path: str | Path) -> Path:
    """All of ``result`` in one compressed ``.npz``: every array under its field's name (``t``,
    ``state``, ``reference``, ``control``, ``rotor_commands``, ``rotor_speeds``), each
    diagnostic as ``diag_<name>`` (``diag_f_hat``, ``diag_flags``, ...), and the
    :func:`result_header` as JSON text under ``quadctl_header``. numpy adds ``.npz`` to a path
    without it; the path returned is the file written. :func:`load_result` reads it back."""
    header = result_header(result)
    arrays = {_npz_name(field, None): getattr(result, field) for field in header["arrays"] if field != "diagnostics"}
    arrays.update({_npz_name("diagnostics", k): v for k, v in result.diagnostics.items()})
    arrays[_HEADER_KEY] = np.array(_json(header))
    path = Path(path)
    if not path.name.endswith(".npz"):  # what numpy.savez does to the name
        path = path.with_name(path.name + ".npz")
    np.savez_compressed(path, **arrays)
    return path


def load_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a ``.npz`` of :func:`save_arrays` as ``{name: array}``, named as in the
    file (``t``, ``state``, ..., ``diag_flags``), the header left out (:func:`load_result`
    reads the whole result)."""
    with np.load(Path(path), allow_pickle=False) as data:
        return {k: data[k] for k in data.files if k != _HEADER_KEY}


def _load_npz(path: Path) -> SimResult:
    with np.load(path, allow_pickle=False) as data:
        if _HEADER_KEY not in data.files:
            raise ParameterError(
                f"{path}: no {_HEADER_KEY!r} entry (written by an older quadctl?): load_arrays reads its arrays"
            )
        header = _unjson(str(data[_HEADER_KEY][()]), f"{path}: {_HEADER_KEY}")
        stored = {k: data[k] for k in data.files if k != _HEADER_KEY}
    layout = header.get("arrays")
    if not isinstance(layout, Mapping) or not isinstance(layout.get("diagnostics"), Mapping):
        raise ParameterError(f"{path}: the header has no layout of the arrays")
    arrays: dict[str, Any] = {"diagnostics": {}}
    wanted = [(f, None, e) for f, e in layout.items() if f != "diagnostics"]
    wanted += [("diagnostics", k, e) for k, e in layout["diagnostics"].items()]
    for field, key, entry in wanted:
        name = _npz_name(field, key)
        if name not in stored:
            raise ParameterError(f"{path}: no array {name!r}")
        values = stored.pop(name)
        if not isinstance(entry, Mapping) or [values.dtype.str, list(values.shape)] != [
            entry.get("dtype"),
            entry.get("shape"),
        ]:
            raise ParameterError(f"{path}: the array {name!r} is not the {entry} the header says")
        if key is None:
            arrays[field] = values
        else:
            arrays["diagnostics"][key] = values
    if stored:
        raise ParameterError(f"{path}: the array {next(iter(stored))!r} is none of the result's")
    return result_from_header(SimResult, header, arrays, str(path))


def _json(value: Any) -> str:
    """One line of JSON; NaN and infinities as ``NaN``, ``Infinity`` (Python reads them back)."""
    return json.dumps(value, allow_nan=True, ensure_ascii=True)


def _unjson(text: str, source: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ParameterError(f"{source}: not valid JSON ({e})") from None


def save_csv(result: SimResult, path: str | Path) -> Path:
    """All of ``result`` as CSV: first the :func:`result_header`, one ``# key: <JSON>`` line per
    entry; then a row of the column names (:func:`~quadctl.flights.record.sample_columns`: ``t, x, ...,
    psid, x_r, ..., psid_r, T, tau1, tau2, tau3``, the rotor arrays, then the diagnostics) and
    one row per recorded sample (none for ``record="metrics"``). Floats are written as ``repr``
    gives them (the shortest text that reads back to the same double; ``nan``, ``-nan`` for a
    NaN with its sign bit set, ``inf``), integers as integers, so :func:`load_csv` reads back
    the arrays bit for bit and :func:`load_result` the whole result; ``pandas.read_csv(path,
    comment="#")`` reads the table. A NaN with a payload, which no text keeps, is refused
    naming its column (:func:`save_arrays` keeps it)."""
    header = result_header(result)
    columns = sample_columns(result)
    text = [_csv_texts(name, v) for name, v in columns.items()]
    path = Path(path)
    with path.open("w", newline="") as f:
        for key, value in header.items():
            f.write(f"# {key}: {_json(value)}\r\n")
        writer = csv.writer(f)
        writer.writerow(columns)
        writer.writerows(zip(*text, strict=True))
    return path


_QUIET_NAN = np.uint64(0x7FF8_0000_0000_0000)
_SIGN = np.uint64(0x8000_0000_0000_0000)


def _csv_texts(name: str, values: np.ndarray) -> list[str]:
    if values.dtype.kind in "biu":
        return [str(int(v)) for v in values.tolist()]
    doubles = values.astype(np.float64)  # exact for every float dtype numpy has up to float64
    texts = [repr(v) for v in doubles.tolist()]
    for i in np.flatnonzero(np.isnan(doubles)):
        bits = doubles[i : i + 1].view(np.uint64)[0]
        if bits & ~_SIGN != _QUIET_NAN:
            raise ParameterError(
                f"column {name!r}, row {i}: a NaN with payload bits {int(bits):#018x} cannot be written as text "
                "(quadctl.io.save_arrays keeps it)",
                name,
            )
        texts[i] = "-nan" if bits & _SIGN else "nan"
    return texts


def _read_csv(path: Path) -> tuple[dict[str, Any] | None, list[str], list[list[str]]]:
    """The header entries (``None`` in a file without them), the column names and the rows."""
    entries: dict[str, Any] = {}
    with path.open(newline="") as f:
        line = f.readline()
        while line.startswith("#"):
            key, sep, value = line[1:].strip().partition(": ")
            if not sep:
                raise ParameterError(f"{path}: the header line {line.strip()!r} is not '# key: <JSON>'")
            entries[key] = _unjson(value, f"{path}: header entry {key!r}")
            line = f.readline()
        rows = list(csv.reader(itertools.chain([line], f) if line else []))
    if not rows:
        return entries or None, [], []
    names, body = rows[0], rows[1:]
    for number, row in enumerate(body, start=len(entries) + 2):
        if len(row) != len(names):
            raise ParameterError(f"{path}, line {number}: {len(row)} values, the header row names {len(names)}")
    return entries or None, names, body


def _parse_column(texts: tuple[str, ...] | list[str], dtype: np.dtype, source: str) -> np.ndarray:
    try:
        if dtype.kind == "f":
            return np.array([float(x) for x in texts], dtype=np.float64).astype(dtype)
        ints = [int(x) for x in texts]
        if dtype.kind == "b":
            if any(v not in (0, 1) for v in ints):
                raise ValueError("a boolean is 0 or 1")
            return np.array(ints, dtype=np.int64).astype(np.bool_)
        return np.array(ints, dtype=dtype)
    except (ValueError, OverflowError) as e:
        raise ParameterError(f"{source}: not {dtype} values ({e})") from None


def _csv_columns(path: Path) -> tuple[dict[str, Any] | None, dict[str, np.ndarray]]:
    header, names, body = _read_csv(path)
    dtypes: dict[str, np.dtype] = {}
    if header is not None:
        layout = header.get("arrays")
        if not isinstance(layout, Mapping) or not isinstance(layout.get("diagnostics"), Mapping):
            raise ParameterError(f"{path}: the header has no layout of the arrays")
        entries = [e for f, e in layout.items() if f != "diagnostics"] + list(layout["diagnostics"].values())
        try:
            dtypes = {str(c): np.dtype(e["dtype"]) for e in entries for c in e["columns"]}
        except (KeyError, TypeError, ValueError) as e:
            raise ParameterError(f"{path}: the layout of the arrays is malformed ({e})") from None
        if list(dtypes) != names:
            raise ParameterError(f"{path}: the header row's columns are not those of the layout")
    cells = list(zip(*body, strict=True)) if body else [()] * len(names)
    columns = {
        name: _parse_column(texts, dtypes.get(name, np.dtype(np.float64)), f"{path}, column {name!r}")
        for name, texts in zip(names, cells, strict=True)
    }
    return header, columns


def load_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a file written by :func:`save_csv` as ``{column: array}``, each of the
    dtype of its array (float64, the flags uint8); in a file without the header lines, every
    column float64."""
    return _csv_columns(Path(path))[1]


def _load_csv_result(path: Path) -> SimResult:
    header, columns = _csv_columns(path)
    if header is None:
        raise ParameterError(
            f"{path}: no '# key: <JSON>' header lines (written by an older quadctl?): load_csv reads its columns"
        )
    return result_from_header(SimResult, header, arrays_from_columns(columns, header["arrays"], str(path)), str(path))


def load_result(path: str | Path) -> SimResult:
    """The :class:`~quadctl.SimResult` a ``.npz`` of :func:`save_arrays` or a ``.csv`` of
    :func:`save_csv` holds (told apart by their first bytes), equal to the one saved: every
    array bit for bit (dtype and shape too), the scenario, controller, backend, status,
    ``t_end``, message and metrics. A file without the header is refused."""
    path = Path(path)
    with path.open("rb") as f:
        zipped = f.read(4) == b"PK\x03\x04"
    return _load_npz(path) if zipped else _load_csv_result(path)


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
