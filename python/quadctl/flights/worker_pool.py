"""Worker processes for flights of controllers written in Python, in which a crash takes only
its own flight.

A controller written in Python runs arbitrary code: it may call ``os._exit``, crash the
interpreter (a segfault in an extension) or be killed by the kernel. In a
``concurrent.futures.ProcessPoolExecutor`` one dead worker breaks the whole pool and every
flight of the batch is lost, finished ones included. Here the parent hands one flight at a time
to each worker and knows which flight each worker holds, so a worker that dies costs exactly
that flight: its row is ``"failed"`` with the exit code or the signal, a new worker takes its
place and the batch goes on.

The workers are started with ``spawn`` (every platform alike) and ignore SIGINT, so a Ctrl-C at
the terminal, or a SIGINT sent to the parent alone, reaches the parent, which stops the workers
and raises ``KeyboardInterrupt``. Results come back in the order of the jobs, whatever the
order in which the workers finish: the rows do not depend on the number of workers.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import signal
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["FlightPool", "death_message"]

_POLL_SECONDS = 0.2
"""How long the parent waits for a worker before it looks again (an interrupt is handled at once)."""


def death_message(exitcode: int | None) -> str:
    """Why a worker process ended, in words: the signal that killed it or its exit code."""
    if exitcode is None:
        return "the worker process ended without an exit code"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the worker process flying it was killed by {name}"
    return f"the worker process flying it exited with code {exitcode}"


def _serve(conn: multiprocessing.connection.Connection, work: Callable[[Any], Any]) -> None:
    """A worker: ``work(job)`` for every job received, until told to stop (``None``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        job = conn.recv()
        if job is None:
            return
        index, payload = job
        conn.send((index, work(payload)))


class _Worker:
    def __init__(self, context: Any, work: Callable[[Any], Any]) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child, work), daemon=True)
        self.process.start()
        child.close()
        self.job: int | None = None

    def stop(self) -> None:
        if self.process.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(timeout=1.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


class FlightPool:
    """``workers`` processes that run ``work(job)`` for each job of :meth:`map`, one job per
    process at a time. A job whose process dies gets ``on_death(job, message)`` as its result.
    Use as a context manager; the processes are started on first use and stopped on exit."""

    def __init__(self, workers: int, work: Callable[[Any], Any], on_death: Callable[[Any, str], Any]) -> None:
        self.size = max(1, int(workers))
        self.work = work
        self.on_death = on_death
        self._context = multiprocessing.get_context("spawn")
        self._workers: list[_Worker] = []

    def __enter__(self) -> FlightPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        workers, self._workers = self._workers, []
        for w in workers:
            w.stop()

    def map(self, jobs: Sequence[Any]) -> list[Any]:
        """``work(job)`` for every job, in the order given."""
        results: list[Any] = [None] * len(jobs)
        pending = list(range(len(jobs)))[::-1]
        done = 0
        try:
            while len(self._workers) < min(self.size, len(jobs)):
                self._workers.append(_Worker(self._context, self.work))
            for w in self._workers:
                w.job = None
            while done < len(jobs):
                for i, w in enumerate(self._workers):
                    if w.job is None and pending:
                        if not w.process.is_alive():  # died while idle: nothing of ours was lost
                            w.stop()
                            self._workers[i] = w = _Worker(self._context, self.work)
                        w.job = pending.pop()
                        w.conn.send((w.job, jobs[w.job]))
                busy = [w for w in self._workers if w.job is not None]
                ready = multiprocessing.connection.wait(
                    [w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=_POLL_SECONDS
                )
                for w in busy:
                    if w.conn in ready or w.conn.poll():
                        try:
                            index, result = w.conn.recv()
                        except (EOFError, OSError):
                            pass  # died while sending: handled below
                        else:
                            results[index] = result
                            w.job = None
                            done += 1
                            continue
                    if w.process.sentinel in ready or not w.process.is_alive():
                        w.process.join()
                        index = w.job
                        assert index is not None
                        results[index] = self.on_death(jobs[index], death_message(w.process.exitcode))
                        done += 1
                        w.conn.close()
                        self._workers[self._workers.index(w)] = _Worker(self._context, self.work)
        except BaseException:
            self.close()  # a KeyboardInterrupt or a failure here: no worker outlives the batch
            raise
        return results
