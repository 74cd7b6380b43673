"""The scenario that ``quadctl run`` and ``quadctl sweep`` fly: a shipped name or a TOML file,
with the gains ``--gains`` names."""

from __future__ import annotations

import argparse

from ..model.gain_rule import GAINS_PRESETS
from ..model.scenario import Scenario
from ..model.scenario_files import resolve_scenario

__all__ = ["add_gains_arg", "scenario_of"]


def add_gains_arg(parser: argparse.ArgumentParser) -> None:
    """``--gains rule|paper``."""
    parser.add_argument(
        "--gains",
        choices=GAINS_PRESETS,
        help="the gains every controller flies: 'rule' (the gain rule's for the scenario's vehicle and rate) "
        "or 'paper' (the paper's); default: the scenario's own",
    )


def scenario_of(args: argparse.Namespace) -> Scenario:
    """``args.scenario`` resolved, with ``args.gains`` when given (``Scenario.replace(gains=...)``)."""
    scenario = resolve_scenario(args.scenario)
    return scenario if args.gains is None else scenario.replace(gains=args.gains)
