"""Files: flights as ``.npz``, ``.csv`` and ``.json`` (:mod:`~quadctl.io.results`, each giving
the whole result back bit for bit), and, re-exported from the model, scenarios as TOML
(:mod:`~quadctl.model.scenario_files`) and a flight's columns
(:func:`~quadctl.flights.record.sample_columns`)."""

from __future__ import annotations

from ..flights.record import sample_columns
from ..model.scenario_files import (
    builtin_scenario,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    resolve_scenario,
    scenario_to_toml,
)
from .results import (
    FORMAT,
    jsonable,
    load_arrays,
    load_csv,
    load_result,
    recovery_json,
    result_header,
    save_arrays,
    save_csv,
    save_metrics,
)

__all__ = [
    "FORMAT",
    "builtin_scenario",
    "builtin_scenarios",
    "jsonable",
    "load_arrays",
    "load_csv",
    "load_result",
    "load_scenario",
    "parse_scenario",
    "recovery_json",
    "resolve_scenario",
    "result_header",
    "sample_columns",
    "save_arrays",
    "save_csv",
    "save_metrics",
    "scenario_to_toml",
]
