"""Hostile and careless input: each case of docs/reliability.md's "Hostile and careless input"
table gets what the table says, in under a second; the table is checked against this one row
by row, so that the docs say what the code does."""

from __future__ import annotations

import math
import re
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import quadctl
from quadctl import batch
from quadctl.cli import main
from quadctl.flights.workers import usable_cores
from quadctl.gym import QuadEnv
from quadctl.io import parse_scenario, save_arrays
from quadctl.studies.sweep_folder import SweepFolder

DOC = Path(__file__).resolve().parent.parent / "docs" / "reliability.md"
BASE = quadctl.scenario("paper-4.1").replace(duration=0.05, disturbances=quadctl.Disturbances())
TOML = (Path(quadctl.__file__).parent / "scenarios" / "paper-4.1.toml").read_text()


def refused(kind: type[BaseException], pattern: str) -> Callable[[Callable[[], object]], None]:
    def check(case: Callable[[], object]) -> None:
        with pytest.raises(kind, match=pattern):
            case()

    return check


def returns(predicate: Callable[[object], bool]) -> Callable[[Callable[[], object]], None]:
    def check(case: Callable[[], object]) -> None:
        assert predicate(case())

    return check


def _more_workers_than_cores() -> object:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = batch.simulate([BASE] * 2, workers=usable_cores() + 1, record="metrics")
    return r, [str(w.message) for w in caught]


def _second_sweep(tmp: Path) -> object:
    with SweepFolder(tmp, {"seed": 0}):
        return batch.monte_carlo(BASE, 2, out_dir=tmp)


def _update(t: float, state: object) -> object:
    c = quadctl.Controller()
    sp = quadctl.setpoint(BASE, 0.0)
    c.update(0.0, np.array(BASE.initial_state), sp)
    return c.update(t, state, sp)


class _ComplexOut:
    def update(self, t, state, setpoint):
        return np.array([7.26, 0, 0, 0], dtype=complex)


def _gym(action: object = None, options: dict | None = None) -> object:
    env = QuadEnv()
    env.reset(seed=0, options=options)
    return env.step(np.zeros(4) if action is None else action)


def _cli_import_failure(tmp: Path) -> object:
    (tmp / "broken_module.py").write_text("x = undefined_name\n")
    import sys

    sys.path.insert(0, str(tmp))
    try:
        return main(["run", "paper-4.1", "--controller", "broken_module:C", "--out", str(tmp / "out")])
    finally:
        sys.path.remove(str(tmp))


# (the case as the docs table says it, what you get as the table says it, the case, the check)
CASES = [
    (
        "`workers=100000` (or any count above 1024)",
        "`ParameterError`: `workers must be an integer in [1, 1024]`",
        lambda tmp: batch.monte_carlo(BASE, 8, workers=100000),
        refused(quadctl.ParameterError, r"workers must be an integer in \[1, 1024\]"),
    ),
    (
        "more `workers` than the cores this process may use",
        "a warning, and the flights fly on the cores (the same rows)",
        lambda tmp: _more_workers_than_cores(),
        returns(lambda out: len(out[0]) == 2 and any("more than the" in w for w in out[1])),
    ),
    (
        "`monte_carlo(base, 10**12)` (rows that cannot fit in memory)",
        "`ParameterError` before anything flies, naming the size and how many flights a call fit",
        lambda tmp: batch.monte_carlo(BASE, 10**12),
        refused(quadctl.ParameterError, r"would keep .* of metrics rows"),
    ),
    (
        "`batch.simulate([])`",
        "an empty `BatchResult` with the columns of every batch",
        lambda tmp: batch.simulate([]),
        returns(lambda r: len(r) == 0 and {"index", "status", "message"} <= set(r.table)),
    ),
    (
        '`vary={"params.m": ("uniform", 0, math.inf)}` (or a bad `choice`, a negative sd)',
        "`ParameterError` naming the parameter and numpy's reason",
        lambda tmp: batch.monte_carlo(BASE, 2, vary={"params.m": ("uniform", 0, math.inf)}),
        refused(quadctl.ParameterError, r"vary\['params.m'\]: bad arguments for 'uniform'"),
    ),
    (
        '`out_dir=""`',
        "`ParameterError` (it would be the working directory)",
        lambda tmp: batch.monte_carlo(BASE, 2, out_dir=""),
        refused(quadctl.ParameterError, r"out_dir must name a folder"),
    ),
    (
        "a second sweep into a folder another sweep holds",
        "`ParameterError` at once, naming the process that holds it",
        _second_sweep,
        refused(quadctl.ParameterError, r"is in use by another sweep \(process \d+"),
    ),
    (
        "a 50 MB scenario file",
        "`ScenarioError` before parsing (at most 1 MiB)",
        lambda tmp: parse_scenario(TOML + "#" + "x" * 50_000_000 + "\n", "big.toml"),
        refused(quadctl.ScenarioError, r"too large for a scenario file"),
    ),
    (
        "500 nested arrays in a scenario file",
        "`ScenarioError` (at most 8 levels)",
        lambda tmp: parse_scenario("a = " + "[" * 500 + "]" * 500 + "\n" + TOML, "deep.toml"),
        refused(quadctl.ScenarioError, r"nest too deep"),
    ),
    (
        "a 400-digit integer in a scenario file",
        "`ScenarioError` naming the key",
        lambda tmp: parse_scenario(TOML.replace("duration = 40.0", "duration = " + "9" * 400), "big-int.toml"),
        refused(quadctl.ScenarioError, r"duration = 9+.* out of the range of a 64-bit float"),
    ),
    (
        "`duration = 1, rate_hz = 1e9`",
        "`ParameterError` that gives the count of control periods it comes to",
        lambda tmp: BASE.replace(duration=1.0, rate_hz=1e9),
        refused(quadctl.ParameterError, r"is 1000000000 control periods"),
    ),
    (
        "`substeps = -1`",
        "`ParameterError` quoting `-1`, as written",
        lambda tmp: BASE.replace(substeps=-1),
        refused(quadctl.ParameterError, r"substeps must be an integer in \[1, 1000\], got -1"),
    ),
    (
        "`QuadParams(m=np.float32(0.74))`, `Controller(rate_hz=np.float32(500))`",
        "accepted, as every real number (numpy scalars of any width)",
        lambda tmp: (quadctl.QuadParams(m=np.float32(0.74)), quadctl.Controller(rate_hz=np.float32(500))),
        returns(lambda out: out[1].rate_hz == 500.0),
    ),
    (
        "a complex state or setpoint given to `Controller.update`",
        "`ParameterError`: `state must be real numbers, got complex ones`",
        lambda tmp: _update(1e-3, np.zeros(12, dtype=complex)),
        refused(quadctl.ParameterError, r"state must be real numbers, got complex ones"),
    ),
    (
        "`Controller.update` with a `t` not after the last update's (a repeat or a step back)",
        "`ParameterError`; the controller is unchanged (`reset()` starts again)",
        lambda tmp: _update(0.0, np.array(BASE.initial_state)),
        refused(quadctl.ParameterError, r"t = 0 is not after the last update.s t = 0; the controller is unchanged"),
    ),
    (
        "a controller written in Python that returns complex numbers",
        "`ControllerOutputError` naming the period",
        lambda tmp: quadctl.simulate(BASE, controller=_ComplexOut()),
        refused(quadctl.ControllerOutputError, r"complex numbers .* at period 0"),
    ),
    (
        "a gym action of shape (2, 2), or of complex numbers",
        "`ParameterError` naming the shape or the complex numbers",
        lambda tmp: _gym(np.zeros((2, 2))),
        refused(quadctl.ParameterError, r"action must have shape \(4,\), got \(2, 2\)"),
    ),
    (
        'a misspelt `reset` option (`options={"intial_state": ...}`)',
        "`ParameterError` listing the options",
        lambda tmp: _gym(options={"intial_state": np.zeros(12)}),
        refused(quadctl.ParameterError, r"unknown option 'intial_state'"),
    ),
    (
        '`io.save_arrays(r, "noext")`',
        "writes `noext.npz` and returns that path",
        lambda tmp: save_arrays(quadctl.simulate(BASE), tmp / "noext"),
        returns(lambda path: path.name == "noext.npz" and path.exists()),
    ),
    (
        "`quadctl run --controller module:Class` whose module fails as it is imported",
        "one line, `quadctl: error: ... cannot import 'module' (NameError: ...)`, exit status 2",
        _cli_import_failure,
        returns(lambda code: code == 2),
    ),
]


@pytest.mark.parametrize(("case", "outcome", "run", "check"), CASES, ids=[c[0][:40] for c in CASES])
def test_each_case_gets_what_the_table_says_in_under_a_second(tmp_path, case, outcome, run, check):
    t0 = time.perf_counter()
    check(lambda: run(tmp_path))
    assert time.perf_counter() - t0 < 1.0


def _doc_rows() -> list[tuple[str, str]]:
    text = DOC.read_text()
    section = text[text.index("## Hostile and careless input") :]
    section = section[: section.find("\n## ", 3)] if "\n## " in section[3:] else section
    rows = []
    for line in section.splitlines():
        if line.startswith("| ") and not line.startswith("| case ") and not re.match(r"^\|[-| ]+\|$", line):
            cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
            rows.append((cells[0], cells[1]))
    return rows


def test_the_docs_table_is_this_table():
    assert _doc_rows() == [(case, outcome) for case, outcome, _, _ in CASES]
