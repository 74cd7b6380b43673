"""Timings of quadctl as Python sees it, in one process and one run (docs/performance.md).

    python3 benches/python_bench.py            # about 40 s on two cores
    python3 benches/python_bench.py --quick    # fewer repeats, about 10 s
    python3 benches/python_bench.py --section 4   # one section

1. The flight of Example 4.1 (40 s at 1 kHz, 40,001 samples) with the Rust core, called from
   Python (`quadctl.simulate(quadctl.scenario("paper-4.1"))`: full recording and metrics),
   metrics only, and full with every result kept alive (fresh memory for each), with the minor
   page faults per flight, against the pure-Python reference (`backend="reference"`), and
   their ratio.
2. One `quadctl.Controller.update` called from Python with numpy float64 inputs, per call,
   returning a new array and writing into `out=` (alternated), next to a bare no-op Python
   call.
3. A batch of paper-4.1 flights, metrics only, with `quadctl.batch.simulate(..., workers=1)`
   and with all cores: throughput (flights/s and control periods/s per core) and the speed-up.
4. A controller written in Python in the core's loop (docs/own-controller.md): the time per
   control period of a flight with the Rust `rbfnn-intsmc`, with a trivial Python controller
   (it returns a constant hover command), and with the same Rust controller inside a Python
   object (`Wrapped`: the same flight bit for bit, through Python), the three alternated
   repeat by repeat; `Wrapped` minus Rust is what the trip through Python costs per period
   (the GIL, two numpy arrays in, 4 numbers out, and `quadctl.Controller.update` called from
   Python).

Every figure is the median of several repeats, with the minimum beside it.
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import statistics
import sys
import time
import timeit
from collections.abc import Callable

import numpy as np
from update_loop import mid_flight_sample  # benches/, beside this script

import quadctl


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def repeat(fn: Callable[[], object], n: int) -> list[float]:
    """Wall-clock seconds of `n` calls of `fn`, one by one."""
    times = []
    for _ in range(n):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def minor_faults(fn: Callable[[], object], n: int) -> float:
    """Median minor (fresh-page) faults of one call of `fn` (Linux and macOS; 0 elsewhere)."""
    try:
        import resource
    except ImportError:  # Windows
        return 0.0
    counts = []
    for _ in range(n):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        fn()
        counts.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    return statistics.median(counts)


def show(label: str, times: list[float], scale: float, unit: str) -> float:
    med = statistics.median(times) * scale
    print(f"  {label:<44} median {med:10.3f} {unit:<9} min {min(times) * scale:10.3f} {unit}  ({len(times)} repeats)")
    return med


def per_call(stmt: str, env: dict[str, object], number: int, repeats: int) -> list[float]:
    """Seconds per execution of the statement `stmt` (names from `env`), one value per repeat
    of `number` executions. A string statement adds no Python frame of its own."""
    return [t / number for t in timeit.repeat(stmt, globals=env, number=number, repeat=repeats)]


def bench_flight(quick: bool) -> None:
    print("1. One flight of Example 4.1 (40 s at 1 kHz, 40,001 samples)")
    s = quadctl.scenario("paper-4.1")
    quadctl.simulate(s)  # warm-up: page in the extension module, allocate once
    n_rust = 5 if quick else 21
    full = show("Rust core, full recording + metrics", repeat(lambda: quadctl.simulate(s), n_rust), 1e3, "ms")
    show(
        "Rust core, metrics only",
        repeat(lambda: quadctl.simulate(s, record="metrics"), n_rust),
        1e3,
        "ms",
    )
    # Each result dropped before the next flight: the allocator may hand the same pages back.
    faults = minor_faults(lambda: quadctl.simulate(s), n_rust)
    kept: list[object] = []
    show(
        "the same, full, every result kept alive",
        repeat(lambda: kept.append(quadctl.simulate(s)), n_rust),
        1e3,
        "ms",
    )
    kept_faults = minor_faults(lambda: kept.append(quadctl.simulate(s)), n_rust)
    kept.clear()
    print(f"  {'minor page faults per flight, full':<44} {faults:10.0f}     (results kept alive: {kept_faults:.0f})")
    n_ref = 1 if quick else 3
    ref = show(
        "pure-Python reference (backend='reference')",
        repeat(lambda: quadctl.simulate(s, backend="reference"), n_ref),
        1e3,
        "ms",
    )
    print(f"  {'reference / Rust (medians, full recording)':<44} {ref / full:10.0f} x")


def bench_update(quick: bool) -> None:
    print("2. One controller update called from Python (numpy float64 inputs)")
    s = quadctl.scenario("paper-4.1")
    # A mid-flight sample: the state and the setpoint 12 s into Example 4.1.
    t, state, setpoint = mid_flight_sample(s)
    number, repeats = (20_000, 5) if quick else (100_000, 15)
    # Each update is the next control period: t must increase (a repeat is refused), so every
    # call takes the next time of a counter, the no-op's calls too.
    env: dict[str, object] = {"state": state, "setpoint": setpoint}

    def restart(c: object) -> None:
        c.reset()  # type: ignore[attr-defined]
        env["tick"] = itertools.count(t, 1.0 / s.rate_hz).__next__

    for name in ("rbfnn-intsmc", "bs-nlhinf"):
        c = quadctl.Controller(name, rate_hz=s.rate_hz)
        env.update(update=c.update, u=np.zeros(4))
        times, into = [], []
        for _ in range(repeats):
            # The integrators and weights restart, so no repeat drifts far; a new array and
            # out= alternate, so that both see the same machine.
            restart(c)
            times += per_call("update(tick(), state, setpoint)", env, number, 1)
            restart(c)
            into += per_call("update(tick(), state, setpoint, out=u)", env, number, 1)
        show(f"Controller({name!r}).update", times, 1e6, "us/call")
        show("  the same, written into out=", into, 1e6, "us/call")
    c = quadctl.Controller("rbfnn-intsmc", rate_hz=s.rate_hz)
    restart(c)
    env.update(update=c.update, state_list=state.tolist(), setpoint_list=setpoint.tolist())
    show(
        "the same with Python lists as inputs",
        per_call("update(tick(), state_list, setpoint_list)", env, number // 4, repeats),
        1e6,
        "us/call",
    )

    def noop(t: float, state: object, setpoint: object) -> None:
        return None

    env["noop"] = noop
    show(
        "bare no-op Python function, same arguments",
        per_call("noop(tick(), state, setpoint)", env, number, repeats),
        1e6,
        "us/call",
    )


def bench_batch(quick: bool) -> None:
    cores = os.cpu_count() or 1
    flights = 16 if quick else 64
    print(f"3. A batch of {flights} flights of Example 4.1, metrics only (quadctl.batch.simulate)")
    scenarios = [quadctl.scenario("paper-4.1")] * flights
    periods = scenarios[0].steps  # control periods per flight
    quadctl.batch.simulate(scenarios[:2], workers=1)  # warm-up
    repeats = 1 if quick else 3
    throughput = {}
    for workers in sorted({1, cores}):
        times = repeat(lambda w=workers: quadctl.batch.simulate(scenarios, workers=w, progress=False), repeats)
        med = show(f"workers={workers}", times, 1.0, "s")
        throughput[workers] = flights / med
        print(f"  {'':<44} {throughput[workers]:10.1f} flights/s")
        per_core = throughput[workers] * periods / workers / 1e6
        print(f"  {'':<44} {per_core:10.2f} M control periods/s/core")
    if cores > 1:
        print(f"  {f'speed-up, {cores} workers over 1':<44} {throughput[cores] / throughput[1]:10.2f} x")


class Hover:
    """The trivial Python controller of section 4: a constant hover command."""

    def __init__(self, scenario: quadctl.Scenario) -> None:
        p = scenario.params
        self.u = np.array([p.m * p.g, 0.0, 0.0, 0.0])

    def update(self, t: float, state: np.ndarray, setpoint: np.ndarray) -> np.ndarray:
        return self.u


class Wrapped:
    """The Rust controller inside a Python object (section 4)."""

    def __init__(self, scenario: quadctl.Scenario) -> None:
        self.c = quadctl.Controller("rbfnn-intsmc", rate_hz=scenario.rate_hz)
        self.update = self.c.update  # no Python frame of its own
        self.reset = self.c.reset


def bench_python_controller(quick: bool) -> None:
    print("4. A controller written in Python in the loop, per control period (10 s at 1 kHz, metrics only)")
    # Example 4.1 without its steps: every flight completes its 10,000 periods (asserted below).
    s = quadctl.scenario("paper-4.1").replace(duration=10.0, disturbances=quadctl.Disturbances())
    periods = s.steps
    quadctl.simulate(s, controller=Hover, record="metrics")  # warm-up
    repeats = 5 if quick else 15
    # Alternate the flights, so that a load from elsewhere on the machine falls on all of them.
    times: dict[str, list[float]] = {"rust": [], "hover": [], "wrapped": []}
    for _ in range(repeats):
        times["rust"] += repeat(lambda: quadctl.simulate(s, record="metrics"), 1)
        times["hover"] += repeat(lambda: quadctl.simulate(s, controller=Hover, record="metrics"), 1)
        times["wrapped"] += repeat(lambda: quadctl.simulate(s, controller=Wrapped, record="metrics"), 1)
    scale = 1e6 / periods
    rust = show("Rust rbfnn-intsmc", times["rust"], scale, "us/period")
    show("trivial Python controller (class Hover)", times["hover"], scale, "us/period")
    wrapped = show("rbfnn-intsmc inside a Python object", times["wrapped"], scale, "us/period")
    print(f"  {'through Python - Rust (medians), per period':<44} {wrapped - rust:10.3f} us")
    for c in ("rbfnn-intsmc", Hover, Wrapped):
        assert quadctl.simulate(s, controller=c, record="metrics").completed
    env: dict[str, object] = {"update": Hover(s).update, "t": 0.5, "state": np.zeros(12), "setpoint": np.zeros(12)}
    show(
        "Hover.update called from Python, alone",
        per_call("update(t, state, setpoint)", env, 100_000, repeats),
        1e6,
        "us/call",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and a smaller batch")
    parser.add_argument("--section", type=int, choices=(1, 2, 3, 4), help="run one section only")
    args = parser.parse_args()
    print(f"quadctl {quadctl.__version__} from {os.path.dirname(quadctl.__file__)}")
    print(f"Python {platform.python_version()}, numpy {np.__version__}, {sys.platform}")
    print(f"CPU: {cpu_model()}, {os.cpu_count()} logical cores")
    sections = (bench_flight, bench_update, bench_batch, bench_python_controller)
    for i, bench in enumerate(sections, start=1):
        if args.section in (None, i):
            bench(args.quick)


if __name__ == "__main__":
    main()
