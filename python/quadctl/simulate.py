"""Fly one scenario with one controller: the function most users call."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._bridge import flight_config, gains_config
from .errors import ParameterError
from .result import SimResult
from .scenario import Scenario

__all__ = ["simulate", "CONTROLLERS", "BACKENDS", "record_every"]

CONTROLLERS = ("rbfnn-intsmc", "pd-intsmc", "bs-nlhinf", "intbs-nlhinf")
"""The controllers quadctl implements (docs/controllers.md)."""
BACKENDS = ("rust", "reference")
"""``rust``: the compiled core. ``reference``: the pure-Python implementation that checks it."""

_DIAGNOSTICS = ("f_hat", "w_norm", "attitude_command", "eta_r_dd", "flags", "noise")


def check_controller(controller: object) -> str:
    if controller not in CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    return str(controller)


def record_every(record: object) -> int:
    """Decimation factor of a ``record=`` argument: ``"full"`` is 1, an integer ``k >= 1`` keeps every k-th sample."""
    if record == "full":
        return 1
    if isinstance(record, (int, np.integer)) and not isinstance(record, bool) and record >= 1:
        return int(record)
    raise ParameterError(f"record must be 'full', 'metrics' or an integer >= 1, got {record!r}")


def simulate(
    scenario: Scenario,
    controller: str = "rbfnn-intsmc",
    backend: str = "rust",
    record: str | int = "full",
) -> SimResult:
    """Fly ``scenario`` with ``controller`` and return a :class:`SimResult`.

    ``backend="rust"`` runs the compiled core (the GIL is released meanwhile);
    ``backend="reference"`` runs the pure-Python implementation (slow; the oracle).
    ``record="full"`` keeps every sample, an integer ``k`` every k-th one. Metrics are always
    computed over the full-rate flight.
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be a quadctl.Scenario, got {type(scenario).__name__}")
    controller = check_controller(controller)
    if backend not in BACKENDS:
        raise ParameterError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    every = record_every(record)
    if backend == "rust":
        raw = _core.simulate(flight_config(scenario), gains_config(scenario.gains), controller, every)
        return _to_result(scenario, controller, backend, raw, full=raw if every == 1 else None)
    from .reference import simulate as reference_simulate

    raw = reference_simulate(scenario, controller)
    result = _to_result(scenario, controller, backend, raw, full=raw)
    if every > 1:
        result = _decimate(result, every)
    return result


def _to_result(scenario: Scenario, controller: str, backend: str, raw: dict[str, Any], full: Any) -> SimResult:
    from .metrics import compute_metrics

    result = SimResult(
        scenario=scenario,
        controller=controller,
        backend=backend,
        t=raw["t"],
        state=raw["state"],
        reference=raw["reference"],
        control=raw["control"],
        diagnostics={k: raw[k] for k in _DIAGNOSTICS},
        status=raw["status"],
        t_end=float(raw["t_end"]),
        message=raw["message"],
    )
    if full is not None:
        result.metrics = compute_metrics(
            full["t"], full["state"], full["reference"], full["control"], scenario.params, _onsets(scenario)
        )
    return result


def _onsets(scenario: Scenario) -> list[tuple[str, float]]:
    from .scenario import CHANNELS

    d = scenario.disturbances
    return [(c, t) for c, m, t in zip(CHANNELS, d.magnitude, d.onset) if m != 0.0]


def _decimate(result: SimResult, every: int) -> SimResult:
    keep = slice(None, None, every)
    result.t = result.t[keep]
    result.state = result.state[keep]
    result.reference = result.reference[keep]
    result.control = result.control[keep]
    result.diagnostics = {k: v[keep] for k, v in result.diagnostics.items()}
    return result
