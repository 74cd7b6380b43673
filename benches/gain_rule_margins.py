"""The gain rule checked by linear analysis: the margins of the rule's loops on drawn vehicles.

Draws ``--n`` vehicles (seeded), from 20 g to 5 kg, with the arm, inertia and rotors scaled
with the mass as the presets of docs/vehicles.md are (arm ``d ~ 0.14 m^(1/3)``, inertia
``I = c m d^2``), motors of 5 to 100 ms and control rates of 200 to 2000 Hz; flies each with
the gain rule's gains (``quadctl.Vehicle.gains``) through ``quadctl.analysis.margins`` (the
loop broken at the plant input, per channel, weights held) and prints the distribution of the
gain and phase margins per channel, and the vehicles below 6 dB or 45 degrees.

    python3 benches/gain_rule_margins.py                     # 200 vehicles, both controllers
    python3 benches/gain_rule_margins.py --n 5 --controller rbfnn-intsmc
    python3 benches/gain_rule_margins.py --controller rbfnn-intsmc --motor-limit 0.15   # the rule's trade-off
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

import quadctl
from quadctl.analysis import margins
from quadctl.analysis.linear import CHANNELS

GM_MIN_DB = 6.0
PM_MIN_DEG = 45.0


def draw_vehicles(n: int, seed: int = 2026) -> list[tuple[quadctl.Vehicle, float]]:
    """``n`` vehicles with their control rates, drawn from ``seed``: mass log-uniform in
    [0.02, 5] kg; arm ``0.14 m^(1/3)`` times a factor in [0.8, 1.25]; ``Ixx = Iyy = c m d^2``
    with ``c`` log-uniform in [0.17, 0.6] (the presets span 0.17 to 0.63), ``Izz`` 1.2 to 2 times
    that; thrust-to-weight in [1.6, 4], top rotor speed ``1100 m^(-1/6)`` rad/s times a factor
    in [0.8, 1.25], ``kappa = (0.015 .. 0.035) b``; motors log-uniform in [5, 100] ms, rate
    log-uniform in [200, 2000] Hz, layout ``+`` or ``x``."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        m = math.exp(rng.uniform(math.log(0.02), math.log(5.0)))
        d = 0.14 * m ** (1.0 / 3.0) * math.exp(rng.uniform(math.log(0.8), math.log(1.25)))
        ixx = math.exp(rng.uniform(math.log(0.17), math.log(0.6))) * m * d * d
        izz = ixx * rng.uniform(1.2, 2.0)
        twr = rng.uniform(1.6, 4.0)
        omega_max = 1100.0 * m ** (-1.0 / 6.0) * math.exp(rng.uniform(math.log(0.8), math.log(1.25)))
        b = twr * m * 9.81 / (4.0 * omega_max**2)
        kappa = rng.uniform(0.015, 0.035) * b
        tau = math.exp(rng.uniform(math.log(0.005), math.log(0.1)))
        rate = math.exp(rng.uniform(math.log(200.0), math.log(2000.0)))
        layout = "+" if rng.uniform() < 0.5 else "x"
        params = quadctl.QuadParams(m=m, d=d, ixx=ixx, iyy=ixx, izz=izz, b=b, kappa=kappa, omega_max=omega_max)
        act = quadctl.Actuators(omega_max=omega_max, omega_min=0.0, motor_tau=tau, layout=layout)
        out.append((quadctl.Vehicle(f"drawn-{i}", params, act), rate))
    return out


def rule_gains(
    vehicle: quadctl.Vehicle, controller: str, rate_hz: float, motor_limit: float | None, rotorpy_se3: bool = False
) -> quadctl.Gains:
    """The gain rule's gains, or (``motor_limit`` given) the rule's with the attitude bandwidth's
    motor limit ``0.8 / tau_m`` replaced by ``motor_limit / tau_m`` and every gain the rule
    derives from the bandwidth derived again (docs/controllers.md, "A gain rule for any
    vehicle"; the rate and authority limits unchanged). ``rotorpy_se3``: SE3 with RotorPy's
    gains on every vehicle, as the rule gave it before it slowed SE3 on slow motors."""
    if controller == "se3" and rotorpy_se3:
        return quadctl.Gains()
    g = vehicle.gains(controller, rate_hz)
    if motor_limit is None or controller == "se3":
        return g
    tau = vehicle.actuators.motor_tau
    # The rule's w_a is the least of three limits; below the rule's motor limit the rate or
    # the authority limit is the one that binds, and it still does if it is the smaller.
    authority = g.k_w if g.k_w < min(0.8 / tau, rate_hz / 25.0) * (1.0 - 1e-12) else math.inf
    wa = min(motor_limit / tau, rate_hz / 25.0, authority)
    p0 = g.adapt_emod * g.lam / 0.1  # |P(0)|^2
    lam = wa / 5.0
    return dataclasses.replace(
        g,
        lam=lam,
        kv=2.0 * lam,
        adapt=lam * lam / p0,
        k_w=wa,
        rho_w=0.05 * wa,
        k_n=2.0 * wa,
        filter_wn=2.0 * wa,
        adapt_emod=0.1 * p0 / lam,
        bs_k1=lam,
        bs_k2=lam,
        bs_lambda=0.5 * lam * lam,
        hinf_w2=wa,
        hinf_w3=wa * wa / 8.0,
    )


def bound_by(vehicle: quadctl.Vehicle, rate_hz: float, wa: float, motor_limit: float | None) -> str:
    """Which of the rule's three limits sets the attitude bandwidth ``wa``."""
    tau = vehicle.actuators.motor_tau
    if math.isclose(wa, (0.8 if motor_limit is None else motor_limit) / tau, rel_tol=1e-9):
        return "motors"
    return "rate" if math.isclose(wa, rate_hz / 25.0, rel_tol=1e-9) else "authority"


def payload_helix(motor_limit: float | None) -> None:
    """The proposed controller with these gains on the presets' helix with an unknown +30 %
    payload (tests/test_flying_real_vehicles.py's flight), against SE3."""
    print("\nhummingbird-helix with +30 % payload, position RMS after 5 s [m]:")
    for name in ("crazyflie", "hummingbird", "px4-sih", "x500"):
        v = quadctl.vehicle(name)
        s = quadctl.scenario("hummingbird-helix").replace(vehicle=v, payload=0.3 * v.params.m)
        ours = quadctl.simulate(s.replace(gains=rule_gains(v, "rbfnn-intsmc", s.rate_hz, motor_limit)), "rbfnn-intsmc")
        se3 = quadctl.simulate(s.replace(gains=v.gains("se3", s.rate_hz)), "se3")
        print(
            f"  {name:12s} rbfnn-intsmc {ours.metrics['pos_rms_after_transient_total']:.4f} ({ours.status}), "
            f"se3 {se3.metrics['pos_rms_after_transient_total']:.4f}"
        )


def substeps_for(vehicle: quadctl.Vehicle, rate_hz: float) -> int:
    """RK4 steps per period: at most half a motor time constant each."""
    return max(1, math.ceil(2.0 / (rate_hz * vehicle.actuators.motor_tau)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200, help="vehicles to draw (default 200)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--controller", action="append", help="rbfnn-intsmc and se3 unless given")
    parser.add_argument(
        "--motor-limit",
        type=float,
        default=None,
        help="the rule with w_a <= MOTOR_LIMIT / tau_m instead of 0.8 / tau_m; also flies the payload helix",
    )
    parser.add_argument("--rotorpy-se3", action="store_true", help="SE3 with RotorPy's gains on every vehicle")
    args = parser.parse_args()
    controllers = args.controller or ["rbfnn-intsmc", "se3"]
    drawn = draw_vehicles(args.n, args.seed)
    start = time.perf_counter()
    for name in controllers:
        gm = np.zeros((len(drawn), 4))
        pm = np.zeros((len(drawn), 4))
        unstable = []
        binding, wa_tau = [], np.zeros(len(drawn))
        for k, (v, rate) in enumerate(drawn):
            gains = rule_gains(v, name, rate, args.motor_limit, args.rotorpy_se3)
            binding.append(bound_by(v, rate, gains.k_w, args.motor_limit))
            wa_tau[k] = gains.k_w * v.actuators.motor_tau
            r = margins(name, v, rate, gains, substeps=substeps_for(v, rate))
            if not r.stable:
                unstable.append(k)
            gm[k] = [r.channels[c].gain_margin_db for c in CHANNELS]
            pm[k] = [r.channels[c].phase_margin_deg for c in CHANNELS]
        rule = "gain rule" if args.motor_limit is None else f"gain rule with w_a <= {args.motor_limit:g} / tau_m"
        if name == "se3" and args.rotorpy_se3:
            rule = "RotorPy's gains"
        slowest = min((drawn[k][0].actuators.motor_tau for k in unstable), default=math.nan)
        print(
            f"\n{name}: {len(drawn)} vehicles (seed {args.seed}), {rule}, weights held; unstable: {len(unstable)}"
            + (f" (motors of {1e3 * slowest:.1f} ms and slower)" if unstable else "")
        )
        print(
            f"{'channel':10s} {'GM min':>7s} {'GM p5':>7s} {'GM med':>7s} {'PM min':>7s} {'PM p5':>7s} {'PM med':>7s}"
        )
        for i, c in enumerate(CHANNELS):
            g, p = gm[:, i], pm[:, i]
            print(
                f"{c:10s} {g.min():7.1f} {np.percentile(g, 5):7.1f} {np.median(g):7.1f} "
                f"{p.min():7.1f} {np.percentile(p, 5):7.1f} {np.median(p):7.1f}"
            )
        if name != "se3":
            worst_pm = pm.min(axis=1)
            for limit in ("motors", "authority", "rate"):
                ks = [k for k in range(len(drawn)) if binding[k] == limit]
                if ks:
                    p = worst_pm[ks]
                    print(f"  w_a bound by {limit:9s}: {len(ks):3d} vehicles, PM {p.min():.1f} to {p.max():.1f} deg")
            for top in (0.1, 0.2, 0.3, 0.5):
                sel = worst_pm[wa_tau <= top]
                if sel.size:
                    print(f"  w_a tau_m <= {top:.1f}: {sel.size:3d} vehicles, PM at least {sel.min():.1f} deg")
        bad = [k for k in range(len(drawn)) if (gm[k] < GM_MIN_DB).any() or (pm[k] < PM_MIN_DEG).any()]
        print(f"below {GM_MIN_DB:g} dB or {PM_MIN_DEG:g} deg on some channel: {len(bad)} of {len(drawn)}")
        worst = sorted(bad, key=lambda k: pm[k].min())[:5]
        for k in worst:
            v, rate = drawn[k]
            p, a = v.params, v.actuators
            print(
                f"  {v.name}: m {p.m:.3f} kg, tau_m {1e3 * a.motor_tau:.1f} ms, {rate:.0f} Hz, "
                f"T/W {v.thrust_to_weight:.2f}: GM {gm[k].min():.1f} dB, PM {pm[k].min():.1f} deg"
            )
    if args.motor_limit is not None:
        payload_helix(args.motor_limit)
    print(f"\n{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
