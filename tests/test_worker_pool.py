"""User code that kills its worker process takes only its own flight
(quadctl.flights.worker_pool).

The controllers are defined at module level so that the worker processes can unpickle them."""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import quadctl
from quadctl.flights.worker_pool import FlightPool, death_message


def short(duration: float = 0.5) -> quadctl.Scenario:
    return quadctl.scenario("paper-4.3").replace(duration=duration, disturbances=quadctl.Disturbances())


class Hover:
    """A constant hover command (flies the short scenario to its end)."""

    def __init__(self, scenario: quadctl.Scenario) -> None:
        self.thrust = scenario.params.m * scenario.params.g

    def update(self, t, state, setpoint):
        return [self.thrust, 0.0, 0.0, 0.0]


class Exits(Hover):
    """Hovers, then ends its process with exit code 3 at t = 0.1 s."""

    def update(self, t, state, setpoint):
        if t >= 0.1:
            os._exit(3)
        return super().update(t, state, setpoint)


class Segfaults(Hover):
    """Hovers, then reads address 0 at t = 0.1 s: the interpreter dies of SIGSEGV."""

    def update(self, t, state, setpoint):
        if t >= 0.1:
            ctypes.string_at(0)
        return super().update(t, state, setpoint)


class SlowHover(Hover):
    """Hovers, a millisecond of wall time a period: a flight that lasts until it is stopped."""

    def update(self, t, state, setpoint):
        time.sleep(1e-3)
        return super().update(t, state, setpoint)


def test_death_messages_name_the_signal_or_the_code():
    assert "SIGSEGV" in death_message(-signal.SIGSEGV)
    assert "SIGKILL" in death_message(-9)
    assert "exited with code 3" in death_message(3)


def test_a_batch_survives_a_controller_that_exits_and_one_that_segfaults():
    s = short()
    controllers = [Hover, Hover, Exits, Hover, Segfaults, Hover, Hover, Hover]
    out = quadctl.batch.simulate([s] * 8, controller=controllers, workers=2, record="metrics")
    status = list(out.table["status"])
    assert status == ["completed"] * 2 + ["failed"] + ["completed"] + ["failed"] + ["completed"] * 3
    messages = list(out.table["message"])
    assert "exited with code 3" in messages[2] and "Exits" in messages[2]
    assert "SIGSEGV" in messages[4] and "Segfaults" in messages[4]
    alone = quadctl.batch.simulate([s], controller=Hover, workers=1, record="metrics")
    # The flights that completed are the flight flown alone, bit for bit.
    for k in (0, 1, 3, 5, 6, 7):
        assert out.table["pos_rms_total"][k] == alone.table["pos_rms_total"][0]


def _square(x: int) -> int:
    return x * x


def _die_on_three(x: int) -> int:
    if x == 3:
        os._exit(7)
    return x * x


def test_the_pool_keeps_the_order_and_replaces_a_dead_worker():
    with FlightPool(2, _die_on_three, lambda job, why: ("died", job, why)) as pool:
        out = pool.map(list(range(8)))
        assert out[:3] == [0, 1, 4] and out[4:] == [16, 25, 36, 49]
        assert out[3][:2] == ("died", 3) and "code 7" in out[3][2]
        assert pool.map([5, 6]) == [25, 36]  # the pool goes on after a death
    with FlightPool(3, _square, lambda job, why: None) as pool:
        assert pool.map(list(range(20))) == [x * x for x in range(20)]


def test_sigint_to_the_parent_alone_stops_the_batch_and_its_workers():
    code = textwrap.dedent(
        f"""
        import sys, time
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        import quadctl
        from test_worker_pool import SlowHover, short
        s = short(20.0)
        print("flying", flush=True)
        try:
            quadctl.batch.simulate([s] * 4, controller=SlowHover, workers=2, record="metrics")
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        """
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "flying"
    deadline = time.monotonic() + 60
    while len(children := _children(p.pid)) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)  # until both workers are up
    assert len(children) >= 2, "no worker processes to stop"
    time.sleep(0.5)
    os.kill(p.pid, signal.SIGINT)  # the parent alone, not its process group
    out, err = p.communicate(timeout=30)
    assert "interrupted" in out, (p.returncode, err[-2000:])
    time.sleep(0.5)
    assert not [c for c in children if _alive(c)], "a worker outlived the interrupted batch"


def _children(pid: int) -> list[int]:
    try:
        text = open(f"/proc/{pid}/task/{pid}/children").read()
    except OSError:
        pytest.skip("no /proc children list on this system")
    return [int(c) for c in text.split()]


def _alive(pid: int) -> bool:
    try:
        state = open(f"/proc/{pid}/stat").read().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_pool_of_one_worker_is_the_same_as_no_pool():
    s = short(0.3)
    one = quadctl.batch.simulate([s] * 3, controller=Hover, workers=1, record="full")
    two = quadctl.batch.simulate([s] * 3, controller=Hover, workers=2, record="full")
    assert np.array_equal(one.stacked("state"), two.stacked("state"))
