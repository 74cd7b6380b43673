"""Throughput of the quadctl.gym environments on one core (docs/gym.md).

    python3 benches/gym_bench.py            # about 30 s
    python3 benches/gym_bench.py --quick    # fewer repeats
    python3 benches/gym_bench.py --only-workers --rounds 7   # 1 against 2 workers only

The process is pinned to one CPU. For each configuration, a vector environment of N = 256
vehicles (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``) takes 200 policy
steps per repeat with actions drawn in advance around the hover action (small random
perturbations, so that most episodes keep flying and the automatic resets are those of a
learning run); the figure is env-steps per second, N x steps / wall-clock time, median of the
repeats with the minimum beside it. The target is 100,000 env-steps/s at N = 256. Then the
single environment (``gymnasium.make``, with gymnasium's wrappers) for comparison, and, on every
core the process had, the vector environment on 1 and 2 workers (``workers=``) taken in turn
(the order swapped every round), their ratio as the median of the rounds' ratios, and whether
both gave the same observations and rewards.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import statistics
import time

import gymnasium
import numpy as np

import quadctl
import quadctl.gym

TARGET = 100_000
CONFIGS = (
    ("quadctl/Hover-v0", {"vehicle": "crazyflie", "action": "wrench"}),
    ("quadctl/Hover-v0", {"vehicle": "crazyflie", "action": "rotors"}),
    ("quadctl/Hover-v0", {"vehicle": "crazyflie", "action": "attitude"}),
    ("quadctl/Hover-v0", {"vehicle": "paper", "action": "attitude"}),
    ("quadctl/Track-v0", {"scenario": "crazyflie-helix", "action": "attitude"}),
    ("quadctl/Track-v0", {"scenario": "hummingbird-wind", "action": "wrench"}),
)
# The onboard sensors and estimator in every episode, and what the policy observes of them:
# reported beside the target, which is the plant's (the estimator runs every control period).
ONBOARD_CONFIGS = (
    ("quadctl/Track-v0", {"scenario": "crazyflie-mocap", "action": "attitude", "observe": "state"}),
    ("quadctl/Track-v0", {"scenario": "crazyflie-mocap", "action": "attitude", "observe": "estimate"}),
    ("quadctl/Track-v0", {"scenario": "crazyflie-mocap", "action": "attitude", "observe": "sensors"}),
)


WORKER_CONFIGS = (
    ("quadctl/Track-v0", {"scenario": "crazyflie-helix", "action": "attitude"}),
    ("quadctl/Track-v0", {"scenario": "crazyflie-mocap", "action": "attitude", "observe": "state"}),
)


def pin_to_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    return "not pinned (no sched_setaffinity)"


def timed_run(envs, actions: np.ndarray, seed: int) -> tuple[float, str]:
    """Seconds for the policy steps of ``actions`` after ``reset(seed)``, and a digest of every
    observation and reward."""
    digest = hashlib.sha256()
    obs, _ = envs.reset(seed=seed)
    digest.update(obs.tobytes())
    start = time.perf_counter()
    for a in actions:
        obs, reward, _, _, _ = envs.step(a)
        digest.update(obs.tobytes())
        digest.update(reward.tobytes())
    return time.perf_counter() - start, digest.hexdigest()


def bench_workers(env_id: str, options: dict, n: int, steps: int, rounds: int) -> tuple[float, float, float, bool]:
    """Median env-steps/s on 1 and on 2 workers, the median of the rounds' ratios, same results."""
    make = gymnasium.make_vec
    envs = {w: make(env_id, num_envs=n, vectorization_mode="vector_entry_point", workers=w, **options) for w in (1, 2)}
    actions = actions_around_hover(envs[1], steps, 0)
    for e in envs.values():  # warm-up
        timed_run(e, actions[:10], 0)
    times: dict[int, list[float]] = {1: [], 2: []}
    digests: set[str] = set()
    for r in range(rounds):
        for w in (1, 2) if r % 2 == 0 else (2, 1):
            t, d = timed_run(envs[w], actions, r)
            times[w].append(t)
            digests.add(f"{r}:{d}")
    ratio = statistics.median(a / b for a, b in zip(times[1], times[2], strict=True))
    rate = {w: n * steps / statistics.median(times[w]) for w in (1, 2)}
    return rate[1], rate[2], ratio, len(digests) == rounds


def actions_around_hover(envs, steps: int, seed: int) -> np.ndarray:
    hover = np.asarray(envs.unwrapped._episodes.hover_action)
    rng = np.random.default_rng(seed)
    a = hover + 0.05 * rng.standard_normal((steps, envs.num_envs, 4))
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def bench_vector(env_id: str, options: dict, n: int, steps: int, repeats: int) -> tuple[float, float, int]:
    envs = gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **options)
    actions = actions_around_hover(envs, steps, 0)
    envs.reset(seed=0)
    for a in actions[:10]:  # warm-up
        envs.step(a)
    rates, ended = [], 0
    for r in range(repeats):
        envs.reset(seed=r)
        start = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = envs.step(a)
            ended += int((terminated | truncated).sum())
        rates.append(n * steps / (time.perf_counter() - start))
    return statistics.median(rates), min(rates), ended


def bench_single(steps: int, repeats: int) -> tuple[float, float]:
    env = gymnasium.make("quadctl/Hover-v0")
    hover = env.unwrapped.hover_action.astype(np.float32)
    rates = []
    for r in range(repeats):
        env.reset(seed=r)
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(hover)
            if terminated or truncated:
                env.reset()
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates), min(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--only-workers", action="store_true", help="only the 1 against 2 workers section")
    parser.add_argument("--rounds", type=int, default=None, help="rounds of the workers section (default 7)")
    args = parser.parse_args()
    cores = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    pinned = pin_to_one_core()
    print(f"quadctl {quadctl.__version__}, gymnasium {gymnasium.__version__}, Python {platform.python_version()}")
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} logical cores, {pinned}")
    n, steps, repeats = args.num_envs, 200, 5 if args.quick else 15
    if not args.only_workers:
        bench_environments(n, steps, repeats)
    if cores is None or len(cores) < 2:
        print("\nWorkers: skipped (fewer than two cores)")
        return
    os.sched_setaffinity(0, cores)
    rounds = args.rounds or (3 if args.quick else 7)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nWorkers, N = {n}, {len(cores)} cores, load average {load:.2f}, {rounds} rounds (env-steps/s)")
    print(f"  {'environment':<18} {'options':<72} {'1 worker':>10} {'2 workers':>10} {'ratio':>6}  same results")
    for env_id, options in WORKER_CONFIGS:
        one, two, ratio, same = bench_workers(env_id, options, n, steps, rounds)
        opts = ", ".join(f"{k}={v}" for k, v in options.items())
        print(f"  {env_id:<18} {opts:<72} {one:10,.0f} {two:10,.0f} {ratio:6.2f}  {'yes' if same else 'NO'}")


def bench_environments(n: int, steps: int, repeats: int) -> None:
    """The vector environments' and the single environment's steps per second."""
    print(f"\nVector environments, N = {n}, {steps} steps per repeat, {repeats} repeats (env-steps/s)")
    print(f"  {'environment':<18} {'options':<72} {'median':>10} {'min':>10}  episode ends")
    worst = float("inf")
    for env_id, options in CONFIGS:
        med, low, ended = bench_vector(env_id, options, n, steps, repeats)
        worst = min(worst, med)
        opts = ", ".join(f"{k}={v}" for k, v in options.items())
        print(f"  {env_id:<18} {opts:<72} {med:10,.0f} {low:10,.0f}  {ended}")
    verdict = "meets" if worst >= TARGET else "MISSES"
    print(f"  slowest median {worst:,.0f} env-steps/s: {verdict} the target of {TARGET:,} at N = {n}")
    print("  with the onboard IMU, mocap and estimator (crazyflie-mocap, 500 Hz, mocap at 100 Hz, 10 ms late):")
    for env_id, options in ONBOARD_CONFIGS:
        med, low, ended = bench_vector(env_id, options, n, steps, repeats)
        opts = ", ".join(f"{k}={v}" for k, v in options.items())
        print(f"  {env_id:<18} {opts:<72} {med:10,.0f} {low:10,.0f}  {ended}")
    med, low = bench_single(2000, repeats)
    print(f"\nSingle environment (gymnasium.make, quadctl/Hover-v0): median {med:,.0f} steps/s, min {low:,.0f}")


if __name__ == "__main__":
    main()
