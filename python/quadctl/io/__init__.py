"""Files: scenarios as TOML (:mod:`~quadctl.io.scenario_files`) and flights as ``.npz``,
``.csv`` and ``.json`` (:mod:`~quadctl.io.results`)."""

from __future__ import annotations

from ..flights.result import sample_columns
from .results import jsonable, load_arrays, load_csv, recovery_json, save_arrays, save_csv, save_metrics
from .scenario_files import (
    builtin_scenario,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    resolve_scenario,
    scenario_to_toml,
)

__all__ = [
    "builtin_scenario",
    "builtin_scenarios",
    "jsonable",
    "load_arrays",
    "load_csv",
    "load_scenario",
    "parse_scenario",
    "recovery_json",
    "resolve_scenario",
    "sample_columns",
    "save_arrays",
    "save_csv",
    "save_metrics",
    "scenario_to_toml",
]
