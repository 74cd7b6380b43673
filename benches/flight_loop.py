"""``N`` metrics-only flights of a shipped scenario, for a profiler: the instructions of a
flight's control period from Python, rotors and allocation included on a real vehicle.

    valgrind --tool=callgrind --callgrind-out-file=cg.1 python3 benches/flight_loop.py crazyflie-helix 1 rule
    valgrind --tool=callgrind --callgrind-out-file=cg.3 python3 benches/flight_loop.py crazyflie-helix 3 rule
    # (total of cg.3 - total of cg.1) / 2 / (duration * rate_hz): instructions a period

The third argument names the gains: ``rule``, the gain rule's for the vehicle
(``Vehicle.gains``), which the real-vehicle scenarios fly when they name none; ``paper``, the
paper's, with which the Crazyflie is lost within 0.1 s.
"""

from __future__ import annotations

import sys

import quadctl


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "crazyflie-helix"
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    s = quadctl.scenario(name)
    if len(sys.argv) > 3:
        s = s.replace(gains=sys.argv[3])
    for _ in range(n):
        r = quadctl.simulate(s, controller="rbfnn-intsmc", record="metrics")
    print(name, r.status, f"{s.duration * s.rate_hz:.0f} periods")


if __name__ == "__main__":
    main()
