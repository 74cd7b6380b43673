"""Flights you can watch: a 3-D drawing of the vehicle, and animations of a flight made of it.

:class:`FlightView` is the one drawing: the vehicle's body frame (an arm from the centre to each
of the four rotors, placed by the vehicle's rotor layout at its arm length ``d``, the rotors as
small circles in the body's x-y plane, the arms toward the nose red), turned by the vehicle's
attitude ``R = Rz(psi) Ry(theta) Rx(phi)`` (eq. 2, :func:`~quadctl.reference.rotation_matrix`),
with the reference path (dashed grey), the reference point (a black cross), the flown trail and
the time as text. :func:`animate` writes a flight's animation with it; the environments of
:mod:`quadctl.gym` render their frames with it (``render_mode="rgb_array"``).

Frames are drawn on matplotlib's Agg canvas (no window, no pyplot); matplotlib is imported when
the first view is made, not with this module, so that ``import quadctl`` and ``import
quadctl.gym`` stay light.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..flights.result import SimResult
from ..model.labels import file_stem
from ..model.scenario import Scenario
from ..reference.dynamics import rotation_matrix
from ..reference.plant import rotor_arms  # the oracle's rotor placement (eq. 1 per layout)

__all__ = ["FlightView", "animate", "frame_times", "vehicle_shape"]

ROTOR_RADIUS = 0.4
"""Radius of a drawn rotor as a fraction of the arm (a drawing: the parameters hold no rotor size)."""
MIN_VEHICLE_SIZE = 0.05
"""The arm is drawn at least this fraction of the view's largest extent (the vehicle is scaled up,
and the drawing says by how much, when at its own size it would be a speck)."""
_CIRCLE = np.linspace(0.0, 2.0 * math.pi, 17)
_NOSE = "#d62728"
_BODY = "#303030"
_TRAIL = "#1f77b4"
_REFERENCE = {"color": "0.55", "linestyle": "--", "linewidth": 0.9}
_MAX_PATH_POINTS = 2000


def vehicle_shape(scenario: Scenario) -> tuple[float, str]:
    """The arm length (m, ``params.d``) and rotor layout (``"+"`` or ``"x"``) of a scenario's
    vehicle; the paper's ideal vehicle (no actuators) is drawn ``"+"``, as in its eq. (1)."""
    layout = "+" if scenario.actuators is None else scenario.actuators.layout
    return float(scenario.params.d), layout


def _positive(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a number, got {value!r}", name)
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"{name} must be finite and > 0, got {value!r}", name)
    return v


def _size(size: Sequence[int]) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
        ok = all(float(v) == int(v) for v in size)
    except (TypeError, ValueError):
        ok = False
    if not ok or not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ParameterError(f"size must be (width, height) in whole pixels within [16, 4096], got {size!r}", "size")
    return w, h


class FlightView:
    """One 3-D view of a quadrotor, redrawn by :meth:`draw` and read out by :meth:`rgb_array`.

    ``bounds``: ``(low, high)`` corners (m) the view must hold; the axes get equal scales (the
    vehicle's tilt is seen as it is), each axis spanning at least half the largest one.
    ``arm`` (m) and ``layout`` place the rotors. ``reference``: ``(n, 3)`` positions of the
    reference path, drawn once. ``scale``: the vehicle drawn ``scale`` times its size; ``None``
    picks 1, or what makes the arm :data:`MIN_VEHICLE_SIZE` of the view, and the time text says
    so. ``size``: the frame in pixels. ``elev``, ``azim``: the camera (degrees). ``time_digits``:
    decimals of the time text.
    """

    def __init__(
        self,
        bounds: tuple[Sequence[float], Sequence[float]],
        arm: float,
        layout: str = "+",
        *,
        reference: np.ndarray | None = None,
        scale: float | None = None,
        size: Sequence[int] = (480, 360),
        title: str | None = None,
        elev: float = 22.0,
        azim: float = -55.0,
        time_digits: int = 2,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import MaxNLocator

        arm = _positive("arm", arm)
        if layout not in ("+", "x"):
            raise ParameterError(f"layout must be '+' or 'x', got {layout!r}", "layout")
        w, h = _size(size)
        lo, hi = (np.asarray(b, dtype=float).reshape(3) for b in bounds)
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi >= lo).all()):
            raise ParameterError(f"bounds must be finite corners (low, high), got {bounds!r}", "bounds")
        centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
        half = np.maximum(half, max(float(half.max()) / 2.0, 2.0 * arm))
        if scale is None:
            scale = max(1.0, MIN_VEHICLE_SIZE * 2.0 * float(half.max()) / arm)
        self.scale = _positive("scale", scale)
        half = half + self.scale * arm * (1.0 + ROTOR_RADIUS)
        self.size = (w, h)
        self.time_digits = int(time_digits)
        dpi = 100.0
        # A hair over the pixel size, so that int(inches * dpi) is the size asked for.
        self.figure = Figure(figsize=((w + 1e-6) / dpi, (h + 1e-6) / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        self.figure.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.93 if title else 0.99)
        ax = self.figure.add_subplot(projection="3d")
        self.ax = ax
        ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
        ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
        ax.set_zlim(centre[2] - half[2], centre[2] + half[2])
        ax.set_box_aspect(tuple(half))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [m]", fontsize=7, labelpad=-8)
        ax.set_ylabel("y [m]", fontsize=7, labelpad=-8)
        ax.set_zlabel("z [m]", fontsize=7, labelpad=-8)
        ax.tick_params(labelsize=6, pad=-2)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_pane_color((0.96, 0.96, 0.96, 1.0))
        if title:
            ax.set_title(title, fontsize=8)
        if reference is not None and len(reference):
            ref = _thinned(np.asarray(reference, dtype=float))
            ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], **_REFERENCE)
        (self._target,) = ax.plot([], [], [], linestyle="", marker="x", markersize=6, color="black")
        (self._trail,) = ax.plot([], [], [], color=_TRAIL, linewidth=1.2)
        body = rotor_arms(layout, arm)
        self._rotors = np.array([(x, y, 0.0) for x, y, _ in body])
        self._nose = [x > 1e-12 * arm for x, _, _ in body]  # the rotors toward the body's x axis
        self._radius = ROTOR_RADIUS * arm
        colors = [_NOSE if n else _BODY for n in self._nose]
        self._arms = [ax.plot([], [], [], color=c, linewidth=2.0, solid_capstyle="round")[0] for c in colors]
        self._discs = [ax.plot([], [], [], color=c, linewidth=1.1)[0] for c in colors]
        self._text = ax.text2D(0.02, 0.97, "", transform=ax.transAxes, fontsize=8, va="top", family="monospace")

    def draw(
        self,
        position: Sequence[float],
        attitude: Sequence[float],
        *,
        t: float | None = None,
        trail: np.ndarray | None = None,
        target: Sequence[float] | None = None,
        note: str = "",
    ) -> None:
        """Place the vehicle at ``position`` (m) with ``attitude`` (phi, theta, psi; rad), the trail
        ``(k, 3)`` behind it, the reference point ``target``, and ``t`` (s) and ``note`` as text."""
        p = np.asarray(position, dtype=float).reshape(3)
        rot = rotation_matrix(np.asarray(attitude, dtype=float).reshape(3)) * self.scale
        centres = p + self._rotors @ rot.T
        ring = np.stack([self._radius * np.cos(_CIRCLE), self._radius * np.sin(_CIRCLE), 0.0 * _CIRCLE], axis=1)
        for i, (arm, disc) in enumerate(zip(self._arms, self._discs, strict=True)):
            c = centres[i]
            arm.set_data_3d([p[0], c[0]], [p[1], c[1]], [p[2], c[2]])
            circle = c + ring @ rot.T
            disc.set_data_3d(circle[:, 0], circle[:, 1], circle[:, 2])
        if trail is not None and len(trail):
            tr = np.asarray(trail, dtype=float)
            self._trail.set_data_3d(tr[:, 0], tr[:, 1], tr[:, 2])
        else:
            self._trail.set_data_3d([], [], [])
        if target is not None:
            q = np.asarray(target, dtype=float).reshape(3)
            self._target.set_data_3d([q[0]], [q[1]], [q[2]])
        else:
            self._target.set_data_3d([], [], [])
        lines = [] if t is None else [f"t = {t:.{self.time_digits}f} s"]
        if self.scale > 1.0:
            lines.append(f"vehicle drawn {self.scale:.2g}x")
        if note:
            lines.append(note)
        self._text.set_text("\n".join(lines))

    def rgb_array(self) -> np.ndarray:
        """The frame as drawn now: ``(height, width, 3)`` uint8."""
        self.canvas.draw()
        return np.array(self.canvas.buffer_rgba(), dtype=np.uint8)[:, :, :3]

    def pixel(self, point: Sequence[float]) -> tuple[float, float]:
        """Where ``point`` (m) falls in the last frame: ``(column, row)`` in pixels from the top left."""
        x, y, z = (float(v) for v in point)
        v = self.ax.get_proj() @ np.array([x, y, z, 1.0])
        col, up = self.ax.transData.transform((v[0] / v[3], v[1] / v[3]))
        return float(col), float(self.size[1] - up)

    def close(self) -> None:
        """Let go of the figure (a view is not used after this)."""
        self.figure.clear()


def _thinned(points: np.ndarray) -> np.ndarray:
    """At most about :data:`_MAX_PATH_POINTS` of ``points`` (the last one kept): a line of the
    whole 1 kHz recording would cost time in every frame and show nothing more."""
    step = max(1, math.ceil(len(points) / _MAX_PATH_POINTS))
    return points if step == 1 else np.concatenate([points[::step], points[-1:]])


def frame_times(result: SimResult, fps: float = 30.0, speed: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The simulated times of an animation's frames, ``t_0 + k speed / fps`` up to the last
    sample, and for each the index of the last sample at or before it."""
    t = np.asarray(result.t, dtype=float)
    n = math.floor((t[-1] - t[0]) * fps / speed + 1e-9) + 1
    times = t[0] + np.arange(n) * (speed / fps)
    index = np.searchsorted(t, times + 1e-9 * max(1.0, abs(t[-1])), side="right") - 1
    return times, np.clip(index, 0, len(t) - 1)


def _writer(path: Path, fps: float) -> Any:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        from matplotlib.animation import PillowWriter

        return PillowWriter(fps=fps)
    if suffix == ".mp4":
        from matplotlib.animation import FFMpegWriter

        if not FFMpegWriter.isAvailable():
            found = shutil.which("ffmpeg")
            where = f"ffmpeg at {found} does not run" if found else "ffmpeg is not on the PATH"
            raise ParameterError(f"animate: writing {path.name} (.mp4) needs ffmpeg, and {where}; write a .gif instead")
        return FFMpegWriter(fps=fps)
    raise ParameterError(f"animate: path must end in .gif or .mp4, got {str(path)!r}", "path")


def animate(
    result: SimResult,
    path: str | os.PathLike[str] | None = None,
    fps: float = 30.0,
    speed: float = 1.0,
    trail: float | None = None,
    *,
    size: Sequence[int] = (480, 360),
    scale: float | None = None,
    elev: float = 22.0,
    azim: float = -55.0,
    title: str | None = None,
) -> Path:
    """Write an animation of a flight and return its path: the vehicle (:class:`FlightView`)
    flying its recorded states, the reference path and point, the flown trail and the time.

    ``path``: a ``.gif`` (matplotlib's Pillow writer) or an ``.mp4`` (needs ``ffmpeg``); default
    ``<scenario>_<controller>.gif`` in the current folder. Frames are ``fps`` per second of the
    animation, sampled from the recorded samples every ``speed / fps`` s of simulated time
    (``speed = 2``: twice as fast as flown), from the first sample to the last (a flight that
    stopped early ends where it stopped, and says why). ``trail``: seconds of flown path shown
    behind the vehicle (``None``: all of it). ``size`` (pixels), ``scale``, ``elev``, ``azim``:
    as for :class:`FlightView`. A flight recorded with ``record="metrics"`` has no samples to
    show and is refused.
    """
    if not isinstance(result, SimResult):
        raise ParameterError(f"animate: expected a SimResult, got {type(result).__name__}")
    if len(result.t) == 0:
        raise ParameterError(
            f"animate: {result!r} has no samples (recorded with record='metrics'); "
            "fly it with record='full' or record=k"
        )
    fps = _positive("fps", fps)
    speed = _positive("speed", speed)
    if trail is not None:
        trail = _positive("trail", trail)
    s = result.scenario
    target = Path(path) if path is not None else Path(f"{file_stem(f'{s.name}_{result.controller}')}.gif")
    writer = _writer(target, fps)
    times, index = frame_times(result, fps, speed)
    position = np.asarray(result.state[:, 0:3], dtype=float)
    reference = np.asarray(result.reference[:, 0:3], dtype=float)
    both = np.concatenate([position, reference])
    arm, layout = vehicle_shape(s)
    view = FlightView(
        (both.min(axis=0), both.max(axis=0)),
        arm,
        layout,
        reference=reference,
        scale=scale,
        size=size,
        title=title if title is not None else f"{s.name} - {result.controller}",
        elev=elev,
        azim=azim,
        time_digits=max(2, math.ceil(-math.log10(speed / fps))),  # every frame's time differs
    )
    stride = max(1, math.ceil(len(result.t) / _MAX_PATH_POINTS))
    t = np.asarray(result.t, dtype=float)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        with writer.saving(view.figure, str(target), dpi=100):
            for k, (tk, i) in enumerate(zip(times, index, strict=True)):
                first = 0 if trail is None else int(np.searchsorted(t, tk - trail, side="left"))
                path_so_far = np.concatenate([position[first : i + 1 : stride], position[i : i + 1]])
                last = k == len(times) - 1
                note = "" if result.completed or not last else f"{result.status} at {result.t_end:.3g} s"
                attitude = result.state[i, 3:6]
                view.draw(position[i], attitude, t=float(tk), trail=path_so_far, target=reference[i], note=note)
                writer.grab_frame()
    finally:
        view.close()
    return target
