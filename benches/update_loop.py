"""``Controller("rbfnn-intsmc").update`` called ``N`` times from Python, for a profiler.

The calls are those of section 2 of ``benches/python_bench.py``: the state and setpoint 12 s
into Example 4.1, the same on every call, into ``out=`` (``python3 benches/update_loop.py N``)
or into a new result each call that the loop drops (``... N new``), from a freshly reset
controller. Run it twice under callgrind and subtract to get the instructions of one call
(interpreter loop, binding and core)::

    valgrind --tool=callgrind --callgrind-out-file=cg.1 python3 benches/update_loop.py 1
    valgrind --tool=callgrind --callgrind-out-file=cg.n python3 benches/update_loop.py 20001
    # (total of cg.n - total of cg.1) / 20000; callgrind_annotate on both for each function

or under ``perf record -e cpu-clock`` (``python3 benches/update_loop.py 3000000``) for the time
shares. Under pyenv, give valgrind the interpreter itself (``python3 -c 'import sys;
print(sys.executable)'``), not its shim.
"""

from __future__ import annotations

import sys

import numpy as np

import quadctl


def mid_flight_sample(s: quadctl.Scenario) -> tuple[float, np.ndarray, np.ndarray]:
    """``t``, the state and the setpoint 12 s into a flight of ``s`` (the inputs of section 2
    of ``benches/python_bench.py``)."""
    flight = quadctl.simulate(s)
    k = int(12.0 * s.rate_hz)
    t = float(flight.t[k])
    return t, np.ascontiguousarray(flight.state[k], dtype=np.float64), quadctl.setpoint(s, t)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    new = len(sys.argv) > 2 and sys.argv[2] == "new"
    s = quadctl.scenario("paper-4.1")
    t, state, setpoint = mid_flight_sample(s)
    c = quadctl.Controller("rbfnn-intsmc", rate_hz=s.rate_hz)
    u = np.zeros(4)
    c.reset()
    if new:
        loop_new(n, c.update, t, state, setpoint)
    else:
        loop(n, c.update, t, state, setpoint, u)


H = 1e-3
"""The control period of Example 4.1: each call is the next period (``t`` must increase)."""


def loop(n: int, update, t: float, state: np.ndarray, setpoint: np.ndarray, u: np.ndarray) -> None:  # noqa: ANN001
    """``n`` calls into ``out=u``, the names local (as ``timeit`` has them)."""
    for _ in range(n):
        update(t, state, setpoint, out=u)
        t += H


def loop_new(n: int, update, t: float, state: np.ndarray, setpoint: np.ndarray) -> None:  # noqa: ANN001
    """``n`` calls, each result dropped (section 2's ``update(tick(), state, setpoint)``)."""
    for _ in range(n):
        update(t, state, setpoint)
        t += H


if __name__ == "__main__":
    main()
