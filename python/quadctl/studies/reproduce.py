"""``quadctl reproduce``: the paper's whole simulation section (Examples 4.1-4.3 and their
comparisons) as figures, arrays, metrics tables and a Markdown report.

Every number in the report comes from the flights this module runs; ``docs/reproduction.md``
holds the committed copy of the generated part, and a test regenerates it to check that it is
current.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis import plot
from ..flights.result import SimResult
from ..flights.simulate import simulate
from ..io.results import save_arrays, save_metrics
from ..model.scenario_files import builtin_scenario

__all__ = [
    "EXAMPLES",
    "Example",
    "fly_examples",
    "fly_sign_like",
    "initial_convergence",
    "report_markdown",
    "claims",
    "reproduce",
]


@dataclass(frozen=True)
class Example:
    """One example of the paper's section 4: a scenario, the controllers it compares, and the
    paper's figures that our figures correspond to."""

    scenario: str
    title: str
    controllers: tuple[str, ...]
    paper_figures: dict[str, str]


EXAMPLES = (
    Example(
        "paper-4.1",
        "Example 4.1: circle, sustained disturbances and parameter uncertainty",
        ("rbfnn-intsmc", "pd-intsmc"),
        {
            "path3d": "Fig. 5",
            "position_tracking": "Fig. 6",
            "position_errors": "Fig. 7",
            "attitude_tracking": "Fig. 8",
            "control_inputs": "Fig. 9",
        },
    ),
    Example(
        "paper-4.2",
        "Example 4.2: line stretches with Gaussian noise on all six degrees of freedom",
        ("rbfnn-intsmc",),
        {
            "noise": "Fig. 10",
            "path3d": "Fig. 11",
            "position_tracking": "Fig. 12",
            "attitude_tracking": "Fig. 13",
            "position_errors": "-",
            "control_inputs": "-",
        },
    ),
    Example(
        "paper-4.3",
        "Example 4.3: vertical helix, against backstepping / nonlinear H-infinity",
        ("rbfnn-intsmc", "bs-nlhinf", "intbs-nlhinf"),
        {
            "path3d": "Fig. 14",
            "position_tracking": "Fig. 15",
            "attitude_tracking": "Fig. 16",
            "position_errors": "-",
            "control_inputs": "-",
        },
    ),
)

TABLE_KEYS = (
    ("pos_rms_total", "pos RMS [m]"),
    ("pos_max_after_transient_total", "pos max t>=5 s [m]"),
    ("steady_state_pos_total", "pos steady state [m]"),
    ("att_rms_total", "att RMS [rad]"),
    ("steady_state_att_total", "att steady state [rad]"),
    ("final_pos_error", "final pos [m]"),
    ("chattering", "TV of T [N]"),
    ("rotor_infeasible_share", "rotor infeasible"),
)


def _progress(enabled: bool) -> Callable[[str], None]:
    def say(msg: str) -> None:
        if enabled:
            print(msg, file=sys.stderr, flush=True)

    return say


def fly_examples(progress: bool = False) -> dict[str, list[SimResult]]:
    """Fly every example with each of its controllers (Rust backend)."""
    say = _progress(progress)
    jobs = [(ex, c) for ex in EXAMPLES for c in ex.controllers]
    out: dict[str, list[SimResult]] = {ex.scenario: [] for ex in EXAMPLES}
    for i, (ex, controller) in enumerate(jobs, 1):
        t0 = time.perf_counter()
        r = simulate(builtin_scenario(ex.scenario), controller=controller)
        say(f"[{i}/{len(jobs)}] {ex.scenario} {controller}: {r.status} in {time.perf_counter() - t0:.2f} s")
        out[ex.scenario].append(r)
    return out


def _fmt(v: object) -> str:
    if v is None:
        return "never"
    if isinstance(v, list):
        v = v[0]
    if isinstance(v, float):
        if v != v:
            return "n/a"
        return f"{v:.4g}"
    return str(v)


def _metrics_table(results: list[SimResult]) -> list[str]:
    head = "| controller | " + " | ".join(label for _, label in TABLE_KEYS) + " |"
    rule = "|---" * (len(TABLE_KEYS) + 1) + "|"
    rows = [head, rule]
    for r in results:
        rows.append(f"| {r.controller} | " + " | ".join(_fmt(r.metrics[k]) for k, _ in TABLE_KEYS) + " |")
    return rows


def _recovery_table(results: list[SimResult]) -> list[str]:
    onsets = [(x["channel"], x["onset"]) for x in results[0].metrics["recovery"]]
    head = "| controller | " + " | ".join(f"{c} at {t:g} s" for c, t in onsets) + " |"
    rows = [head, "|---" * (len(onsets) + 1) + "|"]
    for r in results:
        rows.append(f"| {r.controller} | " + " | ".join(_fmt(x["recovery_time"]) for x in r.metrics["recovery"]) + " |")
    return rows


def initial_convergence(result: SimResult, band: float = 0.05) -> float:
    """Time (s) from which the position error stays inside ``band`` (m) until the first
    disturbance onset (or the end): how fast the controller reaches the reference from the
    initial state. Needs the recorded arrays."""
    onsets = [x["onset"] for x in result.metrics["recovery"]]
    end = min(onsets) if onsets else float("inf")
    e = np.linalg.norm(result.position_error, axis=1)
    window = result.t < end
    outside = np.flatnonzero(~(e[window] <= band))
    if len(outside) == 0:
        return 0.0
    if outside[-1] + 1 >= window.sum():
        return float("inf")
    return float(result.t[outside[-1] + 1])


def _recovery(result: SimResult) -> dict[str, float | None]:
    return {x["channel"]: x["recovery_time"] for x in result.metrics["recovery"]}


SIGN_LIKE_GAINS = {"a_w": 0.01, "a_n": 0.01}
"""Sigmoid widths so small that ``sig_a`` is the sign function for all practical purposes: the
law the paper's sigmoid replaces, flown to show what the sigmoid removes."""


def fly_sign_like() -> SimResult:
    """Example 4.1 with the proposed controller and near-sign switching (:data:`SIGN_LIKE_GAINS`)."""
    s = builtin_scenario("paper-4.1")
    return simulate(s.replace(gains=SIGN_LIKE_GAINS), controller="rbfnn-intsmc")


def claims(flights: dict[str, list[SimResult]], sign_like: SimResult) -> list[tuple[str, str, bool]]:
    """The paper's claims of section 4, each with what we measured and whether it holds.
    ``sign_like`` is :func:`fly_sign_like`'s flight."""
    by = {(s, r.controller): r for s, rs in flights.items() for r in rs}
    m = {k: r.metrics for k, r in by.items()}
    nn1, pd1 = m["paper-4.1", "rbfnn-intsmc"], m["paper-4.1", "pd-intsmc"]
    nn2 = m["paper-4.2", "rbfnn-intsmc"]
    nn3, bs3, ib3 = (m["paper-4.3", c] for c in ("rbfnn-intsmc", "bs-nlhinf", "intbs-nlhinf"))
    rec_nn1 = _recovery(by["paper-4.1", "rbfnn-intsmc"])
    rec_pd1 = _recovery(by["paper-4.1", "pd-intsmc"])
    rec_nn3 = _recovery(by["paper-4.3", "rbfnn-intsmc"])
    rec_ib3 = _recovery(by["paper-4.3", "intbs-nlhinf"])
    worst_nn1 = max((v for v in rec_nn1.values() if v is not None), default=float("nan"))
    conv_nn1 = initial_convergence(by["paper-4.1", "rbfnn-intsmc"])
    conv_pd1 = initial_convergence(by["paper-4.1", "pd-intsmc"])
    out = [
        (
            "4.1: starting far from the reference, the proposed controller reaches it faster than PD/IntSMC",
            f"from an initial error of {np.linalg.norm(by['paper-4.1', 'rbfnn-intsmc'].position_error[0]):.2f} m, "
            f"inside 5 cm for good after {conv_nn1:.2f} s (PD/IntSMC: {conv_pd1:.2f} s)",
            conv_nn1 < conv_pd1,
        ),
        (
            "4.1: the proposed controller follows the reference with null steady-state error "
            "under sustained disturbances and uncertainty",
            f"steady-state position error {nn1['steady_state_pos_total']:.2e} m RMS over the last 5 s; "
            f"every step recovered into 5 cm within {worst_nn1:.2f} s",
            nn1["steady_state_pos_total"] < 0.005 and all(v is not None for v in rec_nn1.values()),
        ),
        (
            "4.1: PD/IntSMC leaves the trajectory when a disturbance arrives and never reaches it again",
            f"steady-state error {pd1['steady_state_pos_total']:.3f} m "
            f"({pd1['steady_state_pos_total'] / nn1['steady_state_pos_total']:.0f} x the proposed controller's); "
            f"recovered into 5 cm after {sum(v is not None for v in rec_pd1.values())} of {len(rec_pd1)} steps",
            pd1["steady_state_pos_total"] > 10 * nn1["steady_state_pos_total"]
            and all(v is None for v in rec_pd1.values()),
        ),
        (
            "4.1: the integral sliding mode attitude loop achieves null steady-state attitude error",
            f"steady-state attitude error {nn1['steady_state_att_total']:.1e} rad under 5 N m torque steps",
            nn1["steady_state_att_total"] < 1e-3,
        ),
        (
            "4.1: the sigmoid keeps the control inputs free of chattering",
            "total variation of tau1..3 over 40 s: "
            + ", ".join(f"{v:.0f}" for v in nn1["chattering"][1:])
            + " N m; with near-sign switching (a = 0.01): "
            + ", ".join(f"{v:.2g}" for v in sign_like.metrics["chattering"][1:])
            + " N m",
            max(nn1["chattering"][1:]) * 1000 < min(sign_like.metrics["chattering"][1:]),
        ),
        (
            "4.2: under Gaussian noise (1 N, 1 N m) the reference is tracked with high accuracy",
            f"max position error after 5 s {nn2['pos_max_after_transient_total']:.3f} m, "
            f"RMS {nn2['pos_rms_after_transient_total']:.4f} m; attitude RMS {nn2['att_rms_total']:.4f} rad",
            nn2["pos_max_after_transient_total"] < 0.1,
        ),
        (
            "4.3: BS/NLH-infinity leaves the trajectory and has no null steady state (no integral term)",
            f"steady-state position error {bs3['steady_state_pos_total']:.3f} m, attitude "
            f"{bs3['steady_state_att_total']:.3f} rad (proposed: {nn3['steady_state_pos_total']:.4f} m, "
            f"{nn3['steady_state_att_total']:.1e} rad)",
            bs3["steady_state_pos_total"] > 0.1 and nn3["steady_state_pos_total"] < 0.03,
        ),
        (
            "4.3: the proposed controller converges faster than IntBS/NLH-infinity",
            "recovery into 5 cm after the force steps x, y, z: proposed "
            + ", ".join(_fmt(rec_nn3[c]) for c in "xyz")
            + " s; IntBS "
            + ", ".join(_fmt(rec_ib3[c]) for c in "xyz")
            + f" s (IntBS steady state {ib3['steady_state_pos_total']:.3f} m)",
            all(rec_nn3[c] is not None and rec_ib3[c] is not None and rec_nn3[c] <= rec_ib3[c] for c in "xyz"),
        ),
    ]
    return out


def report_markdown(flights: dict[str, list[SimResult]], sign_like: SimResult, figure_dir: str = "figures") -> str:
    """The generated report: per example its metrics, recovery times and figures; then the claims."""
    lines = [
        "# Reproduction of the paper's simulation section",
        "",
        "Generated by `quadctl reproduce` (Rust backend, 1 kHz control, RK4). Metrics are defined in",
        "`docs/metrics.md`; the recovery band is 5 cm on the position error norm, the steady state",
        "the last 5 s, the transient the first 5 s. `never`: the error was still outside the band",
        "when the next disturbance arrived (or at the end).",
        "",
    ]
    for ex in EXAMPLES:
        results = flights[ex.scenario]
        lines += [f"## {ex.title}", "", f"Scenario `{ex.scenario}`; controllers: " + ", ".join(ex.controllers), ""]
        lines += _metrics_table(results) + [""]
        lines += ["Recovery time after each disturbance onset [s]:", ""] + _recovery_table(results) + [""]
        lines += ["| figure | paper |", "|---|---|"]
        for name, paper in ex.paper_figures.items():
            lines.append(f"| ![{ex.scenario} {name}]({figure_dir}/{ex.scenario}_{name}.png) | {paper} |")
        lines.append("")
    lines += ["## The paper's claims, measured", "", "| claim | measured | holds |", "|---|---|---|"]
    for claim, measured, holds in claims(flights, sign_like):
        lines.append(f"| {claim} | {measured} | {'yes' if holds else 'NO'} |")
    lines.append("")
    return "\n".join(lines)


BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"


def update_doc(doc: Path, report: str) -> None:
    """Put ``report`` between the markers ``<!-- report:begin -->`` and ``<!-- report:end -->``
    of ``doc`` (the hand-written text around them stays)."""
    text = doc.read_text() if doc.exists() else f"{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        raise ValueError(f"{doc} has no {BEGIN} ... {END} block")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    doc.write_text(f"{head}{BEGIN}\n{report.strip()}\n{END}{tail}")


def reproduce(out: Path, progress: bool = True, doc: Path | None = None) -> Path:
    """Run everything; write ``out/report.md``, ``out/figures/*.png``, ``out/data/*.npz|json``.
    Prints the metrics tables; returns the report's path. With ``doc``, also refresh the
    generated block of that Markdown file (figure links relative to it)."""
    say = _progress(progress)
    t0 = time.perf_counter()
    out = Path(out)
    figures, data = out / "figures", out / "data"
    figures.mkdir(parents=True, exist_ok=True)
    data.mkdir(parents=True, exist_ok=True)
    flights = fly_examples(progress)
    sign_like = fly_sign_like()
    for ex in EXAMPLES:
        results = flights[ex.scenario]
        for r in results:
            save_arrays(r, data / f"{ex.scenario}_{r.controller}.npz")
            save_metrics(r, data / f"{ex.scenario}_{r.controller}.json")
        say(f"drawing the figures of {ex.scenario}")
        plot.save_figures(results, figures, prefix=ex.scenario)
        if "noise" in ex.paper_figures:
            r = results[0]
            fig = plot.noise(r.diagnostics["noise"], r.t, scenario=r.scenario)
            fig.savefig(figures / f"{ex.scenario}_noise.png", dpi=120)
            plot._pyplot().close(fig)
    report = out / "report.md"
    text = report_markdown(flights, sign_like)
    report.write_text(text)
    if doc is not None:
        rel = os.path.relpath(figures, Path(doc).parent)
        update_doc(Path(doc), report_markdown(flights, sign_like, figure_dir=Path(rel).as_posix()))
    print(text)
    say(f"wrote {report} and the figures in {figures} in {time.perf_counter() - t0:.1f} s")
    return report
