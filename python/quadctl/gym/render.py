"""The frames of :mod:`quadctl.gym`'s environments (``render_mode="rgb_array"``, docs/gym.md).

An environment that renders keeps a short trail of each drawn vehicle's positions (a ring buffer
written once per step) and draws a frame on request with the drawing of
:func:`quadctl.plot.animate` (:class:`~quadctl.analysis.animation.FlightView`): the vehicle at
its true state, the reference point at its time, the trail, and, for the track task, the
reference path of an episode. An environment that does not render makes none of this.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..analysis.animation import FlightView, vehicle_shape
from ..model.trajectories import sample_reference

__all__ = ["RENDER_MODES", "TRAIL_SECONDS", "FRAME_SIZE", "EnvRenderer"]

RENDER_MODES = ["rgb_array"]
"""What ``render_mode`` may be besides ``None``: ``render()`` returns ``(H, W, 3)`` uint8 frames."""
TRAIL_SECONDS = 1.0
"""The trail behind a rendered vehicle: its positions over the last second of policy steps."""
FRAME_SIZE = (480, 360)
"""Width and height of a frame (pixels)."""
_VIEW_PAD = 0.5
"""Room around the reference in a frame (m), at most the episode's ``max_position_error``: a
hover's initial positions are drawn within 0.5 m of its target."""


class EnvRenderer:
    """Trails and frames of the first ``count`` vehicles of an environment of ``config`` (an
    :class:`~quadctl.gym.EnvConfig`)."""

    def __init__(self, config: Any, count: int) -> None:
        self.config = config
        self.count = int(count)
        self._length = max(2, round(TRAIL_SECONDS * config.policy_rate_hz))
        self._trail = np.zeros((self.count, self._length, 3))
        self._records = 0
        self._start = np.zeros(self.count, dtype=np.int64)
        self._view: FlightView | None = None

    def clear(self, which: Sequence[int] | np.ndarray | None = None) -> None:
        """Start new trails (of the vehicles ``which``; default all): their episodes began anew."""
        if which is None:
            self._start[:] = self._records
        else:
            which = np.asarray(which, dtype=np.int64)
            self._start[which[which < self.count]] = self._records

    def record(self, states: np.ndarray) -> None:
        """Add the positions of ``states`` (``(n >= count, 12)``) to the trails."""
        self._trail[:, self._records % self._length] = states[: self.count, 0:3]
        self._records += 1

    def trail(self, k: int) -> np.ndarray:
        """Vehicle ``k``'s positions since its episode began, at most :data:`TRAIL_SECONDS` of them."""
        first = max(int(self._start[k]), self._records - self._length)
        return self._trail[k, np.arange(first, self._records) % self._length]

    def frame(self, k: int, state: np.ndarray, t: float) -> np.ndarray:
        """The ``(H, W, 3)`` uint8 frame of vehicle ``k`` at ``state`` and time ``t`` (s)."""
        view = self._view if self._view is not None else self._make_view()
        target = sample_reference(self.config.scenario.trajectory, float(t))[0:3]
        view.draw(state[0:3], state[3:6], t=float(t), trail=self.trail(k), target=target)
        return view.rgb_array()

    def _make_view(self) -> FlightView:
        cfg = self.config
        s = cfg.scenario
        steps = np.arange(cfg.max_steps + 1) * (cfg.decimation / s.rate_hz)
        path = sample_reference(s.trajectory, steps)[:, 0:3]
        pad = min(cfg.max_position_error, _VIEW_PAD)
        arm, layout = vehicle_shape(s)
        self._view = FlightView(
            (path.min(axis=0) - pad, path.max(axis=0) + pad),
            arm,
            layout,
            reference=path if cfg.task == "track" else None,
            size=FRAME_SIZE,
            title="hover" if cfg.task == "hover" else f"track - {s.name}",
            time_digits=max(2, math.ceil(math.log10(cfg.policy_rate_hz))),
        )
        return self._view

    def close(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None
