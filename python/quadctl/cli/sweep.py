"""``quadctl sweep``: a Monte Carlo sweep from the command line, resumable, with a summary plot."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import plot
from ..errors import ParameterError
from ..flights.python_controllers import controller_label, load_controller
from ..model.labels import file_stem
from ..studies import batch
from .scenario_args import scenario_of

__all__ = ["parse_vary", "run_sweep", "SUMMARY_METRICS"]

SUMMARY_METRICS = ("pos_rms_total", "pos_max_after_transient_total", "steady_state_pos_total", "att_rms_total")


def parse_vary(items: list[str]) -> dict[str, Any]:
    """``NAME=KIND:ARGS`` to a ``vary`` mapping: ``params.m=uniform:0.6:0.9``,
    ``params.ixx=normal:0.004:0.0004``, ``gains.kv=choice:10,15,20``, ``gains.kv=12``."""
    vary: dict[str, Any] = {}
    for item in items:
        name, sep, spec = item.partition("=")
        if not sep or not name or not spec:
            raise ParameterError(f"--vary {item!r}: expected NAME=KIND:ARGS, e.g. params.m=uniform:0.6:0.9")
        kind, _, args = spec.partition(":")
        try:
            if not args:
                vary[name] = float(kind)
            elif kind == "choice":
                vary[name] = ("choice", [float(v) for v in args.split(",")])
            else:
                vary[name] = (kind, *(float(v) for v in args.split(":")))
        except ValueError:
            raise ParameterError(f"--vary {item!r}: the arguments must be numbers") from None
    return vary


def _summary(table: dict[str, np.ndarray], key: str) -> str:
    if key not in table:  # no flight got as far as metrics (every run refused)
        return f"{key:34s} (no completed flight)"
    v = table[key][table["status"] == "completed"]
    if len(v) == 0:
        return f"{key:34s} (no completed flight)"
    q = np.percentile(v, [50, 95])
    return f"{key:34s} median {q[0]:.4g}  p95 {q[1]:.4g}  max {v.max():.4g}"


def run_sweep(args: argparse.Namespace) -> int:
    """The ``quadctl sweep`` command; after Ctrl-C it prints one line and returns 130, the
    finished chunks staying on disk for the same command to resume."""
    scenario = scenario_of(args)
    vary = parse_vary(args.vary)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, written = {}, []
    for name in args.controller or ["rbfnn-intsmc"]:
        controller: object = name
        if ":" in name:  # your own controller, module:Class (docs/own-controller.md)
            controller = load_controller(name)
            name = controller_label(controller)
        chunks = out / "chunks" / file_stem(name)
        try:
            r = batch.monte_carlo(
                scenario,
                args.n,
                vary=vary,
                seed=args.seed,
                workers=args.workers,
                controller=controller,
                out_dir=chunks,
                progress=True,
            )
        except KeyboardInterrupt:
            done = len(list(chunks.glob("chunk_*.json")))
            print(
                f"quadctl sweep: interrupted; {done} finished chunks are kept in {chunks}, "
                "run the same command again to resume",
                file=sys.stderr,
            )
            return 128 + signal.SIGINT  # what a shell reports after Ctrl-C
        table = r.to_csv(out / f"{file_stem(f'{scenario.name}_{name}')}.csv")
        written.append(table)
        results[name] = r
        failed = len(r.failed)
        print(f"\n{name}: {len(r)} flights, {failed} did not complete")
        for key in SUMMARY_METRICS:
            print("  " + _summary(r.table, key))
        if failed:
            first = int(r.failed[0])
            print(f"  e.g. run {first}: {r.table['message'][first]}")
    fig = plot.error_distributions(results, SUMMARY_METRICS, title=f"{scenario.name}: {args.n} flights")
    path = out / f"{file_stem(scenario.name)}_summary.png"
    fig.savefig(path, dpi=120)
    plot._pyplot().close(fig)
    written.append(path)
    print(f"\nwrote {len(written)} files (and the chunks under {out / 'chunks'}):")
    for p in written:
        print(f"  {p}")
    return 0
