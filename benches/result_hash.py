"""One SHA-256 of what 70 flights give, to show that a change leaves every result bit for bit.

Seven scenarios (``paper-4.1``, ``-4.2``, ``-4.3``, ``crazyflie-helix``, ``hummingbird-wind``,
``crazyflie-payload`` and ``paper-4.1`` with disturbance noise) by the five controllers, each
recorded in full and every third sample: every recorded array, the diagnostics, the metrics
and the status go into the hash. The real-vehicle scenarios fly with the paper's gains, asked
for by name (``gains="paper"``): the flights the hash was first taken of, whose rotors saturate
at once and whose divergence is a result like any other. Run it with two builds and compare the
lines::

    python3 benches/result_hash.py     # 70 <hex digest>, about 2 s
"""

from __future__ import annotations

import hashlib

import quadctl

SCENARIOS = ["paper-4.1", "paper-4.2", "paper-4.3", "crazyflie-helix", "hummingbird-wind", "crazyflie-payload"]


def main() -> None:
    h = hashlib.sha256()
    scenarios = [quadctl.scenario(n).replace(gains="paper") for n in SCENARIOS]
    noisy = quadctl.Noise(sd=(1.0, 0.5, 0.0, 0.1, 0.1, 0.02), seed=7)
    scenarios.append(quadctl.scenario("paper-4.1").replace(noise=noisy))
    n = 0
    for s in scenarios:
        for c in quadctl.CONTROLLERS:
            for record in ("full", 3):
                r = quadctl.simulate(s, controller=c, record=record)
                arrays = (r.t, r.state, r.reference, r.control, r.rotor_commands, r.rotor_speeds)
                for a in (*arrays, *r.diagnostics.values()):
                    h.update(a.tobytes())
                h.update(repr(r.metrics).encode())
                h.update(r.status.encode())
                n += 1
    print(n, h.hexdigest())


if __name__ == "__main__":
    main()
