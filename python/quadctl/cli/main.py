"""The ``quadctl`` command line.

``quadctl run SCENARIO`` flies one scenario and writes arrays, metrics and figures (and, with
``--animate``, each flight as a GIF);
``quadctl scenarios`` lists what ships; ``quadctl reproduce`` regenerates the paper's
simulation section; ``quadctl sweep`` runs a Monte Carlo sweep.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..analysis import plot
from ..analysis.animation import animate
from ..analysis.metrics import metrics_table
from ..errors import QuadctlError
from ..flights.python_controllers import load_controller
from ..flights.simulate import BACKENDS, simulate
from ..io.results import save_arrays, save_csv, save_metrics
from ..model.labels import CONTROLLERS, file_stem
from ..model.scenario_files import builtin_scenarios
from ..studies.real_vehicles import write_report
from ..studies.reproduce import reproduce
from .scenario_args import add_gains_arg, scenario_of
from .sweep import run_sweep

__all__ = ["main", "EXIT_INTERRUPTED"]

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT, as shells report it; ``quadctl sweep`` too)."""


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = scenario_of(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, written = [], []
    for name in args.controller:
        controller = _controller(name)
        r = simulate(scenario, controller=controller, backend=args.backend)
        stem = file_stem(f"{scenario.name}_{r.controller}")
        written.append(save_arrays(r, out / f"{stem}.npz"))
        written.append(save_metrics(r, out / f"{stem}.json"))
        if args.csv:
            written.append(save_csv(r, out / f"{stem}.csv"))
        if args.animate:
            written.append(animate(r, out / f"{stem}.gif", fps=args.fps, speed=args.speed))
        if not r.completed:
            print(f"{r.controller}: {r.status} - {r.message}", file=sys.stderr)
        results.append(r)
    written += plot.save_figures(results, out, prefix=scenario.name)
    print(metrics_table(results))
    print(f"\nwrote {len(written)} files:")
    for path in written:
        print(f"  {path}")
    return 0


def _controller(name: str) -> object:
    """A built-in controller's name, or the class, factory or object that ``module:Class`` names."""
    if ":" not in name:
        return name
    return load_controller(name)


def _controller_arg(name: str) -> str:
    """``--controller``: a built-in name or ``module:Class`` / ``file.py:Class`` (loaded later)."""
    if name in CONTROLLERS or ":" in name:
        return name
    raise argparse.ArgumentTypeError(
        f"invalid choice: {name!r} (choose from {', '.join(CONTROLLERS)}, or give module:Class for your own)"
    )


def _cmd_scenarios(args: argparse.Namespace) -> int:
    for name, description in builtin_scenarios().items():
        print(f"{name:20s} {description}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    reproduce(Path(args.out), progress=not args.quiet, doc=Path(args.update_doc) if args.update_doc else None)
    return 0


def _cmd_real_vehicles(args: argparse.Namespace) -> int:
    write_report(Path(args.out), doc=Path(args.update_doc) if args.update_doc else None, progress=not args.quiet)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    return run_sweep(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="quadctl",
        description="Quadrotor flight control: the paper's adaptive RBF network / integral sliding mode "
        "controller, its baselines and real vehicles (docs: README.md, docs/).",
        epilog="Start with: quadctl scenarios; quadctl run crazyflie-helix --out flights; "
        "quadctl reproduce --out reproduction",
    )
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="fly one scenario; write .npz, .json and .png files")
    run.add_argument("scenario", help="a shipped scenario name (see 'quadctl scenarios') or a .toml file")
    run.add_argument(
        "--controller",
        action="append",
        type=_controller_arg,
        metavar="NAME|module:Class",
        help=f"controller to fly: {', '.join(CONTROLLERS)}, or your own as module:Class or file.py:Class "
        "(docs/own-controller.md); repeat to compare; default rbfnn-intsmc",
    )
    run.add_argument("--backend", choices=BACKENDS, default="rust")
    run.add_argument("--out", default="out", help="output folder (default ./out)")
    run.add_argument("--csv", action="store_true", help="also write every sample of each flight as a .csv file")
    run.add_argument(
        "--animate", action="store_true", help="also write each flight in 3-D as a .gif (quadctl.plot.animate)"
    )
    run.add_argument("--fps", type=float, default=15.0, help="frames per second of --animate (default 15)")
    run.add_argument(
        "--speed", type=float, default=1.0, help="--animate's simulated seconds per second shown (default 1)"
    )
    add_gains_arg(run)
    run.set_defaults(func=_cmd_run)

    sc = sub.add_parser("scenarios", help="list the shipped scenarios")
    sc.set_defaults(func=_cmd_scenarios)

    rep = sub.add_parser("reproduce", help="regenerate the paper's simulation section (figures, tables, report)")
    rep.add_argument("--out", default="reproduction", help="output folder (default ./reproduction)")
    rep.add_argument("--quiet", action="store_true", help="no progress output")
    rep.add_argument("--update-doc", metavar="MD", help="also refresh the generated block of this Markdown file")
    rep.set_defaults(func=_cmd_reproduce)

    rv = sub.add_parser("real-vehicles", help="every controller on every real-vehicle scenario (table, figures)")
    rv.add_argument("--out", default="real-vehicles", help="output folder (default ./real-vehicles)")
    rv.add_argument("--quiet", action="store_true", help="no output but the files")
    rv.add_argument("--update-doc", metavar="MD", help="also refresh the generated block of this Markdown file")
    rv.set_defaults(func=_cmd_real_vehicles)

    sw = sub.add_parser("sweep", help="Monte Carlo sweep of a scenario")
    sw.add_argument("scenario", help="a shipped scenario name or a .toml file")
    sw.add_argument("--n", type=int, required=True, help="number of flights")
    sw.add_argument("--workers", type=int, default=None, help="threads (default: all cores)")
    sw.add_argument(
        "--controller",
        action="append",
        type=_controller_arg,
        metavar="NAME|module:Class",
        help="controller to sweep (repeat to compare), as for 'quadctl run'",
    )
    sw.add_argument("--seed", type=int, default=0)
    sw.add_argument("--vary", action="append", default=[], help="NAME=SPEC, e.g. params.m=uniform:0.6:0.9")
    sw.add_argument("--out", default="sweep", help="output folder (default ./sweep)")
    add_gains_arg(sw)
    sw.set_defaults(func=_cmd_sweep)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "run" and not args.controller:
        args.controller = ["rbfnn-intsmc"]
    try:
        return int(args.func(args))
    except QuadctlError as e:
        print(f"quadctl: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"quadctl {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
