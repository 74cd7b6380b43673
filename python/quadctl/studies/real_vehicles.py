"""Every shipped controller on every real-vehicle scenario: the vehicle x scenario x controller
table and the figures of ``docs/real-vehicles.md`` (``quadctl real-vehicles --out DIR``).

The paper's four controllers fly twice: with the paper's gains, asked for by name
(``gains="paper"``), and as the scenarios ship, with the gain rule's for the vehicle
(:meth:`quadctl.Vehicle.gains`, docs/controllers.md); ``se3`` flies as shipped too, where the
rule gives it its own inertia-normalised gains (RotorPy's). What a flight shows is reported as
it happens, divergence included.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from ..analysis import plot
from ..flights.result import SimResult
from ..flights.simulate import simulate
from ..model.gain_rule import GainRule
from ..model.labels import CONTROLLERS
from ..model.params import Gains
from ..model.scenario_files import builtin_scenario
from .reproduce import update_doc

__all__ = ["SCENARIOS", "SOAK", "fly_all", "report_markdown", "write_report"]

SCENARIOS = ("crazyflie-helix", "crazyflie-payload", "hummingbird-helix", "hummingbird-wind", "hummingbird-noise-1h")
"""The real-vehicle scenarios, in the order of the table."""
SOAK = "hummingbird-noise-1h"
"""The hour-long flight: kept every :data:`SOAK_EVERY`-th sample, for the first/last ten minutes."""
SOAK_EVERY = 50
FIGURE_SCENARIOS = ("crazyflie-helix", "crazyflie-payload", "hummingbird-wind")


GAINS = ("paper", "rule")
"""The two gain sets of the paper's controllers in the table."""


def gains_label(r: SimResult) -> str:
    """What the flight's scenario asked for: ``"own"`` for se3 (whose gains are its own under
    either set), ``"rule"`` for a :class:`~quadctl.GainRule`, ``"paper"`` for the paper's
    gains (``Gains()``), ``"named"`` for other gains."""
    if r.controller == "se3":
        return "own"
    gains = r.scenario.gains
    if isinstance(gains, GainRule):
        return "rule" if not gains.changes else "named"
    return "paper" if gains == Gains() else "named"


def fly_all() -> dict[str, list[SimResult]]:
    """Each real-vehicle scenario flown by every controller as shipped (the gain rule), the
    paper's controllers also with the paper's gains asked for by name, first."""
    out = {}
    for name in SCENARIOS:
        scenario = builtin_scenario(name)
        record = SOAK_EVERY if name == SOAK else "full"
        flights = []
        for c in CONTROLLERS:
            sets = [scenario] if c == "se3" else [scenario.replace(gains="paper"), scenario]
            flights += [simulate(s, controller=c, record=record) for s in sets]
        out[name] = flights
    return out


def _window_rms(r: SimResult, lo: float, hi: float) -> float:
    keep = (r.t >= lo) & (r.t < hi)
    if not np.any(keep):
        return math.nan
    e = r.position_error[keep]
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))


def _fmt(v: float, unit: str = "") -> str:
    if isinstance(v, float) and math.isnan(v):
        return "-"
    if unit == "mm":
        return f"{1000 * v:.3g}"
    if unit == "%":
        return f"{100 * v:.0f}"
    return f"{v:.3g}"


def _row(r: SimResult) -> list[str]:
    m = r.metrics
    s = r.scenario
    outcome = "completed" if r.completed else f"lost at {r.t_end:.3g} s"
    cells = [
        s.vehicle_name,
        s.name,
        r.controller,
        gains_label(r),
        outcome,
        _fmt(m["pos_rms_after_transient_total"], "mm") if r.completed else "-",
        _fmt(m["pos_max_after_transient_total"], "mm") if r.completed else "-",
        _fmt(max(m["rotor_at_max_share"]), "%"),
        _fmt(max(m["rotor_at_min_share"]), "%"),
        _fmt(m["rotor_infeasible_share"], "%"),
    ]
    if s.name == SOAK and r.completed:
        first, last = _window_rms(r, 0.0, 600.0), _window_rms(r, s.duration - 600.0, s.duration + 1.0)
        cells.append(f"first 10 min {1000 * first:.3g} mm, last 10 min {1000 * last:.3g} mm")
    else:
        cells.append("")
    return cells


def report_markdown(flights: dict[str, list[SimResult]], figure_dir: str = "figures") -> str:
    """The table and the figure links."""
    lines = [
        "| vehicle | scenario | controller | gains | outcome | pos RMS t >= 5 s [mm] | pos max t >= 5 s [mm] "
        "| a rotor at max [% of time] | a rotor at min [% of time] | command infeasible [% of time] | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in SCENARIOS:
        for r in flights[name]:
            lines.append("| " + " | ".join(_row(r)) + " |")
    lines += ["", "Rotor speeds (solid), their commands (thin) and limits (dotted); position errors:", ""]
    for name in FIGURE_SCENARIOS:
        lines.append(f"![{name} rotor speeds]({figure_dir}/{name}_rotor_speeds.png)")
        lines.append(f"![{name} position errors]({figure_dir}/{name}_position_errors.png)")
    return "\n".join(lines) + "\n"


def write_report(out: Path, doc: Path | None = None, progress: bool = True) -> Path:
    """Fly everything; write ``out/report.md`` and ``out/figures/*.png``; with ``doc``, refresh
    its generated block (between ``<!-- report:begin -->`` and ``<!-- report:end -->``)."""
    t0 = time.perf_counter()
    out = Path(out)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    flights = fly_all()
    for name in FIGURE_SCENARIOS:
        results = [r for r in flights[name] if gains_label(r) != "paper"]
        for what, draw in (("rotor_speeds", plot.rotor_speeds), ("position_errors", plot.position_errors)):
            fig = draw(results)
            fig.savefig(figures / f"{name}_{what}.png", dpi=110)
            plot._pyplot().close(fig)
    report = out / "report.md"
    report.write_text(report_markdown(flights))
    if doc is not None:
        rel = os.path.relpath(figures, Path(doc).parent)
        update_doc(Path(doc), report_markdown(flights, figure_dir=Path(rel).as_posix()))
    if progress:
        print(report.read_text())
        print(f"wrote {report} and the figures in {figures} in {time.perf_counter() - t0:.1f} s")
    return report
