"""Fly one scenario with one controller: the function most users call."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._bridge import flight_config, scenario_gains_config
from .errors import ParameterError
from .memory import check_recording, recorded_bytes
from .result import SimResult
from .scenario import Scenario

__all__ = ["simulate", "CONTROLLERS", "BACKENDS", "record_every"]

CONTROLLERS: tuple[str, ...] = tuple(_core.controller_names())
"""The controllers quadctl implements (docs/controllers.md), in the core's order."""
BACKENDS = ("rust", "reference")
"""``rust``: the compiled core. ``reference``: the pure-Python implementation that checks it."""

_DIAGNOSTICS = ("f_hat", "w_norm", "attitude_command", "eta_r_dd", "flags", "noise")
_ROTORS = ("rotor_commands", "rotor_speeds")


def check_controller(controller: object) -> str:
    if controller not in CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    return str(controller)


def record_every(record: object) -> int | None:
    """Decimation of a ``record=`` argument: ``"full"`` is 1, an integer ``k >= 1`` keeps every
    k-th sample, ``"metrics"`` (``None``) keeps no samples at all, only the metrics."""
    if record == "full":
        return 1
    if record == "metrics":
        return None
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
    ``record="full"`` keeps every sample, an integer ``k`` every k-th one, ``"metrics"`` none
    (the arrays are then empty). Metrics are always computed over the full-rate flight: by the
    core while it flies (Rust), or by :func:`quadctl.metrics.compute_metrics` (reference).

    A recording larger than the memory this process can still allocate is refused before the
    flight with a :class:`ParameterError` naming the size (:mod:`quadctl.memory`); the
    reference backend keeps every sample while it flies, whatever ``record`` says. Ctrl-C
    stops a Rust flight within about 0.1 s (``KeyboardInterrupt``).
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be a quadctl.Scenario, got {type(scenario).__name__}")
    if not isinstance(controller, str):  # a controller written in Python (docs/own-controller.md)
        from .python_controllers import check_any_controller, simulate_python

        return simulate_python(scenario, check_any_controller(controller), backend, record)
    controller = check_controller(controller)
    if backend not in BACKENDS:
        raise ParameterError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    every = record_every(record)
    steps = scenario.steps
    if backend == "rust":
        check_recording(lambda k: recorded_bytes(steps, k), every, f"simulate({scenario.name!r})", reuses_spare=True)
        raw = _core.simulate(flight_config(scenario), scenario_gains_config(scenario, controller), controller, every)
        return result_from_core(scenario, controller, raw)
    from .metrics import compute_metrics, onsets_of
    from .reference import simulate as reference_simulate

    check_recording(
        lambda k: recorded_bytes(steps, k),
        1,
        f"simulate({scenario.name!r}, backend='reference')",
        hint="backend='rust' with record=k or record='metrics' (the reference keeps every sample)",
    )
    raw = reference_simulate(scenario, controller)
    # A flight stopped before its first sample (a faulted input at t = 0) has no metrics.
    raw["metrics"] = {}
    if len(raw["t"]):
        raw["metrics"] = compute_metrics(
            raw["t"],
            raw["state"],
            raw["reference"],
            raw["control"],
            scenario.params,
            onsets_of(scenario),
            actuators=scenario.actuators,
            rotor_commands=raw["rotor_commands"],
        )
    if every != 1:
        raw = _decimate(raw, every)
    return _to_result(scenario, controller, backend, raw)


def result_from_core(scenario: Scenario, controller: str, raw: dict[str, Any]) -> SimResult:
    """A :class:`SimResult` from the dictionary ``_core.simulate`` returns (arrays may be absent)."""
    if "t" not in raw:
        raw = dict(raw, **_empty_arrays())
    return _to_result(scenario, controller, "rust", raw)


def _to_result(scenario: Scenario, controller: str, backend: str, raw: dict[str, Any]) -> SimResult:
    return SimResult(
        scenario=scenario,
        controller=controller,
        backend=backend,
        t=raw["t"],
        state=raw["state"],
        reference=raw["reference"],
        control=raw["control"],
        diagnostics={k: raw[k] for k in _DIAGNOSTICS},
        rotor_commands=raw["rotor_commands"],
        rotor_speeds=raw["rotor_speeds"],
        status=raw["status"],
        t_end=float(raw["t_end"]),
        message=raw["message"],
        metrics=raw.get("metrics", {}),
    )


_WIDTHS = {"t": 0, "state": 12, "reference": 12, "control": 4, "f_hat": 3, "w_norm": 0}
_WIDTHS.update({"attitude_command": 2, "eta_r_dd": 3, "flags": 0, "noise": 6})
_WIDTHS.update({"rotor_commands": 4, "rotor_speeds": 4})


def _empty_arrays() -> dict[str, np.ndarray]:
    out = {}
    for key, width in _WIDTHS.items():
        dtype = np.uint8 if key == "flags" else np.float64
        out[key] = np.zeros((0, width) if width else (0,), dtype=dtype)
    return out


def _decimate(raw: dict[str, Any], every: int | None) -> dict[str, Any]:
    if every is None:
        return dict(raw, **_empty_arrays())
    return {k: (v[::every] if k in _WIDTHS else v) for k, v in raw.items()}
