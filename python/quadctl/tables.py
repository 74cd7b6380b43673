"""Flat tables of results: one scalar column per quantity, for CSV files and pandas.

A flight becomes one row per recorded sample. Its columns, in order: ``t``; every per-sample
array of :class:`~quadctl.result.SimResult` (``state``, ``reference``, ``control`` and any other
``(n, ...)`` array the result carries), one column per component; then every diagnostic. A
component is named by the array's labels where it has them (``x`` ... ``psid`` for ``state``,
``x_r`` ... ``psid_r`` for ``reference``, ``T`` ... ``tau3`` for ``control``, ``f_hat_x``,
``attitude_command_phi``, ``noise_x``, ...), otherwise ``<array>_<column index>``.

pandas is optional (``pip install "quadctl[pandas]"``): it is imported by the ``to_dataframe``
methods only, never by ``import quadctl``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InternalError
from .result import CONTROL_LABELS, STATE_LABELS, SimResult
from .scenario import CHANNELS

if TYPE_CHECKING:  # pandas is optional: imported when a data frame is made
    import pandas

__all__ = ["COMPONENT_LABELS", "sample_columns", "result_dataframe", "table_dataframe", "require_pandas"]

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


def _add(columns: dict[str, np.ndarray], name: str, values: np.ndarray, n: int) -> None:
    values = np.asarray(values)
    if values.shape[:1] != (n,):
        raise InternalError(f"array {name!r} has shape {values.shape}, expected {n} rows")
    if values.ndim == 1:
        pairs: list[tuple[str, np.ndarray]] = [(name, values)]
    else:
        flat = values.reshape(n, -1)
        pairs = list(zip(_component_names(name, flat.shape[1]), flat.T, strict=True))
    for column, v in pairs:
        if column in columns:
            raise InternalError(f"two arrays of the result give the column {column!r}")
        columns[column] = v


def sample_columns(result: SimResult) -> dict[str, np.ndarray]:
    """The per-sample columns of ``result`` (see the module doc), each of length ``len(result.t)``;
    the values are those of the result's arrays (views where possible), not copies rounded."""
    n = len(result.t)
    columns: dict[str, np.ndarray] = {}
    _add(columns, "t", result.t, n)
    for f in dataclasses.fields(result):
        value = getattr(result, f.name)
        if f.name != "t" and isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n:
            _add(columns, f.name, value, n)
    for name, value in result.diagnostics.items():
        _add(columns, name, value, n)
    return columns


def require_pandas() -> Any:
    """The ``pandas`` module, or an ImportError that says how to install it."""
    try:
        import pandas
    except ImportError as e:
        raise ImportError(
            'to_dataframe() needs pandas, which quadctl does not install by default: pip install "quadctl[pandas]"'
        ) from e
    return pandas


def result_dataframe(result: SimResult) -> pandas.DataFrame:
    """One row per recorded sample, the columns of :func:`sample_columns`; ``attrs`` holds the
    scenario name, controller, backend, status, ``t_end`` and message."""
    pd = require_pandas()
    df = pd.DataFrame(sample_columns(result))
    df.attrs.update(
        scenario=result.scenario.name,
        controller=result.controller,
        backend=result.backend,
        status=result.status,
        t_end=result.t_end,
        message=result.message,
    )
    return df


def table_dataframe(table: Mapping[str, np.ndarray]) -> pandas.DataFrame:
    """A table of equal-length columns (a :class:`~quadctl.batch.BatchResult` table) as a data
    frame with the same columns in the same order."""
    pd = require_pandas()
    return pd.DataFrame({k: np.asarray(v) for k, v in table.items()})
