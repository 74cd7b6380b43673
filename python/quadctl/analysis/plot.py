"""Figures of a flight, after the paper's Figures 5-16.

Each function takes one :class:`~quadctl.SimResult` or a list of them (overlaid, one
colour per result, labelled by controller name), draws the reference once (dashed black) and
marks the disturbance onsets of the first result's scenario with thin vertical lines labelled
by channel. Every function returns a :class:`matplotlib.figure.Figure`; none of them shows it.

| function | content | paper |
|---|---|---|
| :func:`path3d` | 3-D path vs reference | Figs. 5, 11, 14 |
| :func:`position_tracking` | x, y, z vs reference over time | Figs. 6, 12, 15 |
| :func:`position_errors` | position errors over time | Fig. 7 |
| :func:`attitude_tracking` | phi, theta, psi vs their (filtered) references, and the errors | Figs. 8, 13, 16 |
| :func:`control_inputs` | T, tau1, tau2, tau3 | Fig. 9 |
| :func:`noise` | the applied noise on the six channels | Fig. 10 |
| :func:`rotor_speeds` | the four rotor speeds, their commands and limits | (real vehicles) |
| :func:`animate` | a GIF or MP4 of the flight in 3-D (:mod:`~quadctl.analysis.animation`) | |

:func:`save_figures` writes the five result figures as PNG files. When no display is available
(and no backend was chosen), matplotlib is switched to the non-interactive "Agg" backend.
matplotlib is imported when the first figure is drawn, not with this module, so that
``import quadctl`` stays light.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError
from ..flights.result import SimResult
from ..model.labels import CHANNELS, file_stem
from ..model.scenario import Scenario
from ..reference.metrics import METRIC_UNITS
from .animation import animate

if TYPE_CHECKING:  # annotations only: matplotlib is imported when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "FIGURES",
    "animate",
    "attitude_tracking",
    "control_inputs",
    "noise",
    "path3d",
    "position_errors",
    "position_tracking",
    "rotor_speeds",
    "save_figures",
    "error_distributions",
]

Results = SimResult | Sequence[SimResult]

_REF_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.1, "zorder": 3}
_LINE_WIDTH = 1.3
_ONSET_STYLE = {"color": "0.55", "linestyle": ":", "linewidth": 0.8}
_CHANNEL_TEXT = {
    "x": r"$D_{\xi x}$",
    "y": r"$D_{\xi y}$",
    "z": r"$D_{\xi z}$",
    "phi": r"$D_{\eta 1}$",
    "theta": r"$D_{\eta 2}$",
    "psi": r"$D_{\eta 3}$",
}
_POS_NAMES = ("x", "y", "z")
_ATT_NAMES = (r"$\phi$", r"$\theta$", r"$\psi$")
_ATT_WORDS = ("roll", "pitch", "yaw")
_TIME_LABEL = "time t [s]"


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def _headless() -> bool:
    if os.environ.get("MPLBACKEND") or "matplotlib.pyplot" in sys.modules or "ipykernel" in sys.modules:
        return False  # a backend was chosen, or will be, by the user or the notebook
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return False


def _pyplot() -> ModuleType:
    """``matplotlib.pyplot``, imported on first use; with no display and no backend chosen, the
    "Agg" backend is selected first."""
    import matplotlib

    if _headless():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _as_list(results: Results) -> list[SimResult]:
    items = [results] if isinstance(results, SimResult) else list(results)
    if not items:
        raise ParameterError("plot: no results given")
    for r in items:
        if not isinstance(r, SimResult):
            raise ParameterError(f"plot: expected a SimResult, got {type(r).__name__}")
        if len(r.t) == 0:
            raise ParameterError(f"plot: {r!r} has no samples")
    return items


def _labels(results: list[SimResult]) -> list[str]:
    names = [r.controller for r in results]
    out = []
    for r, name in zip(results, names, strict=True):
        if names.count(name) > 1:
            name = f"{name} ({r.scenario.name}, {r.backend})"
        if not r.completed:
            name = f"{name} ({r.status} at {r.t_end:.3g} s)"
        out.append(name)
    return out


def _colors(n: int) -> list[str]:
    import matplotlib

    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
    return [cycle[i % len(cycle)] for i in range(n)]


def _title(results: list[SimResult], what: str) -> str:
    names = sorted({r.scenario.name for r in results})
    return f"{what} - scenario {', '.join(names)}"


def _onsets(scenario: Scenario | None, t_max: float) -> list[tuple[float, str]]:
    """Onset times within the plotted range, channels at the same time merged into one label."""
    if scenario is None:
        return []
    d = scenario.disturbances
    by_time: dict[float, list[str]] = {}
    for c, m, t0 in zip(CHANNELS, d.magnitude, d.onset, strict=True):
        if m != 0.0 and t0 <= t_max:
            by_time.setdefault(float(t0), []).append(_CHANNEL_TEXT[c])
    return [(t0, ", ".join(names)) for t0, names in sorted(by_time.items())]


def _mark_onsets(axes: Sequence[Axes], onsets: list[tuple[float, str]], label_axes: Sequence[Axes]) -> None:
    for ax in axes:
        for t0, _ in onsets:
            ax.axvline(t0, **_ONSET_STYLE)
    for ax in label_axes:
        for t0, text in onsets:
            ax.text(
                t0,
                1.01,
                text,
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=8,
                color="0.35",
                clip_on=False,
            )


def _references(results: list[SimResult], colors: list[str], labels: list[str], cols: slice):
    """(array, style, label) of the references to draw: the first result's, dashed black; another
    result's only where it differs from the first (e.g. another controller's attitude command)."""
    first = results[0]
    out = [(first.t, first.reference[:, cols], dict(_REF_STYLE), "reference")]
    for r, c, lab in zip(results[1:], colors[1:], labels[1:], strict=True):
        ref = r.reference[:, cols]
        same = len(r.t) == len(first.t) and np.allclose(r.t, first.t) and np.allclose(ref, first.reference[:, cols])
        if not same:
            out.append((r.t, ref, {"color": c, "linestyle": "--", "linewidth": 0.9, "zorder": 3}, f"reference ({lab})"))
    if len(out) > 1:
        out[0] = (*out[0][:3], f"reference ({labels[0]})")
    return out


def _t_max(results: list[SimResult]) -> float:
    return max(float(r.t[-1]) for r in results)


def _finish_time_axes(fig: Figure, axes: Sequence[Axes], results: list[SimResult], legend_ax: Axes) -> None:
    t0 = min(float(r.t[0]) for r in results)
    t1 = _t_max(results)
    for ax in axes:
        if t1 > t0:
            ax.set_xlim(t0, t1)
        ax.grid(True, linewidth=0.4, alpha=0.5)
    legend_ax.legend(loc="best", fontsize=8, framealpha=0.85)


def _stacked(n: int, title: str, height: float = 2.2) -> tuple[Figure, list[Axes]]:
    fig, axes = _pyplot().subplots(n, 1, sharex=True, figsize=(9, 0.9 + height * n), squeeze=False)
    axs = list(axes[:, 0])
    fig.suptitle(title)
    axs[-1].set_xlabel(_TIME_LABEL)
    return fig, axs


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def path3d(results: Results, title: str | None = None) -> Figure:
    """The 3-D path of each flight against the reference path (paper Figs. 5, 11, 14).

    A circle marks each flight's start; the first flight's position at each disturbance onset
    is marked and labelled by channel."""
    rs = _as_list(results)
    labels, colors = _labels(rs), _colors(len(rs))
    fig = _pyplot().figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    first = rs[0]
    ax.plot(first.reference[:, 0], first.reference[:, 1], first.reference[:, 2], label="reference", **_REF_STYLE)
    for r, c, lab in zip(rs, colors, labels, strict=True):
        ax.plot(r.state[:, 0], r.state[:, 1], r.state[:, 2], color=c, linewidth=_LINE_WIDTH, label=lab)
        ax.scatter([r.state[0, 0]], [r.state[0, 1]], [r.state[0, 2]], color=c, marker="o", s=25)
    for t0, text in _onsets(first.scenario, float(first.t[-1])):
        k = int(np.searchsorted(first.t, t0, side="left"))
        k = min(k, len(first.t) - 1)
        p = first.state[k, 0:3]
        ax.scatter([p[0]], [p[1]], [p[2]], color="0.3", marker="x", s=30)
        ax.text(p[0], p[1], p[2], f" {text}", fontsize=8, color="0.3")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title or _title(rs, "3-D path (o: start, x: disturbance onset)"))
    ax.legend(loc="upper left", fontsize=8)
    return fig


def position_tracking(results: Results, title: str | None = None) -> Figure:
    """x, y, z of each flight against the reference over time, three stacked axes (Figs. 6, 12, 15)."""
    rs = _as_list(results)
    labels, colors = _labels(rs), _colors(len(rs))
    fig, axs = _stacked(3, title or _title(rs, "Position tracking"))
    refs = _references(rs, colors, labels, slice(0, 3))
    for i, ax in enumerate(axs):
        for tr, ref, style, lab in refs:
            ax.plot(tr, ref[:, i], label=lab, **style)
        for r, c, lab in zip(rs, colors, labels, strict=True):
            ax.plot(r.t, r.state[:, i], color=c, linewidth=_LINE_WIDTH, label=lab)
        ax.set_ylabel(f"{_POS_NAMES[i]} [m]")
    _mark_onsets(axs, _onsets(rs[0].scenario, _t_max(rs)), axs[:1])
    _finish_time_axes(fig, axs, rs, axs[0])
    fig.tight_layout()
    return fig


def position_errors(results: Results, title: str | None = None) -> Figure:
    """Position tracking errors ``e = reference - state`` over time, three stacked axes (Fig. 7)."""
    rs = _as_list(results)
    labels, colors = _labels(rs), _colors(len(rs))
    fig, axs = _stacked(3, title or _title(rs, "Position tracking errors (reference - state)"))
    for i, ax in enumerate(axs):
        ax.axhline(0.0, color="0.6", linewidth=0.6)
        for r, c, lab in zip(rs, colors, labels, strict=True):
            ax.plot(r.t, r.reference[:, i] - r.state[:, i], color=c, linewidth=_LINE_WIDTH, label=lab)
        ax.set_ylabel(f"error $e_{_POS_NAMES[i]}$ [m]")
    _mark_onsets(axs, _onsets(rs[0].scenario, _t_max(rs)), axs[:1])
    _finish_time_axes(fig, axs, rs, axs[0])
    fig.tight_layout()
    return fig


def attitude_tracking(results: Results, title: str | None = None) -> Figure:
    """phi, theta, psi against their references (left) and the attitude errors (right), 3 x 2 axes
    (Figs. 8, 13, 16).

    The references of phi and theta are the filtered commands each controller generated, so when
    overlaid flights' references differ, each one's is drawn dashed in its own colour besides the
    first flight's (dashed black); each error is against the flight's own reference."""
    rs = _as_list(results)
    labels, colors = _labels(rs), _colors(len(rs))
    fig, axes = _pyplot().subplots(3, 2, sharex=True, figsize=(12, 7.6), squeeze=False)
    fig.suptitle(
        title or _title(rs, "Attitude vs filtered attitude references (left), errors = reference - angle (right)")
    )
    left, right = list(axes[:, 0]), list(axes[:, 1])
    refs = _references(rs, colors, labels, slice(3, 6))
    for i in range(3):
        ax, axe = left[i], right[i]
        for tr, ref, style, lab in refs:
            ax.plot(tr, ref[:, i], label=lab, **style)
        axe.axhline(0.0, color="0.6", linewidth=0.6)
        for r, c, lab in zip(rs, colors, labels, strict=True):
            ax.plot(r.t, r.state[:, 3 + i], color=c, linewidth=_LINE_WIDTH, label=lab)
            axe.plot(r.t, r.reference[:, 3 + i] - r.state[:, 3 + i], color=c, linewidth=_LINE_WIDTH, label=lab)
        ax.set_ylabel(f"{_ATT_WORDS[i]} {_ATT_NAMES[i]} [rad]")
        axe.set_ylabel(f"error {_ATT_NAMES[i]} [rad]")
    for ax in (left[-1], right[-1]):
        ax.set_xlabel(_TIME_LABEL)
    onsets = _onsets(rs[0].scenario, _t_max(rs))
    _mark_onsets(left + right, onsets, [left[0], right[0]])
    _finish_time_axes(fig, left + right, rs, left[0])
    fig.tight_layout()
    return fig


def control_inputs(results: Results, title: str | None = None) -> Figure:
    """The four control inputs T, tau1, tau2, tau3 over time, four stacked axes (Fig. 9).

    Drawn as steps (each value is held over its control period); the thrust axis also shows the
    hover thrust ``m g`` of the first flight's vehicle (dotted)."""
    rs = _as_list(results)
    labels, colors = _labels(rs), _colors(len(rs))
    fig, axs = _stacked(4, title or _title(rs, "Control inputs"), height=1.9)
    names = ("thrust T [N]", r"$\tau_1$ (roll) [N m]", r"$\tau_2$ (pitch) [N m]", r"$\tau_3$ (yaw) [N m]")
    p = rs[0].scenario.params
    axs[0].axhline(p.m * p.g, color="0.4", linestyle=":", linewidth=0.9, label=f"hover m g = {p.m * p.g:.3g} N")
    for i, ax in enumerate(axs):
        for r, c, lab in zip(rs, colors, labels, strict=True):
            ax.plot(r.t, r.control[:, i], color=c, linewidth=1.0, drawstyle="steps-post", label=lab)
        ax.set_ylabel(names[i])
    _mark_onsets(axs, _onsets(rs[0].scenario, _t_max(rs)), axs[:1])
    _finish_time_axes(fig, axs, rs, axs[0])
    fig.tight_layout()
    return fig


def rotor_speeds(results: Results, title: str | None = None) -> Figure:
    """The four rotor speeds over time (solid) with their commands (thin) and the vehicle's
    speed limits (dotted), four stacked axes. On the ideal plant the "speeds" are the signed
    speeds the control needs (negative: a negative squared speed, which no rotor makes)."""
    rs = _as_list(results)
    labels, colors = _labels(rs), _colors(len(rs))
    fig, axs = _stacked(4, title or _title(rs, "Rotor speeds"), height=1.7)
    act = rs[0].scenario.actuators
    limits = (0.0, rs[0].scenario.params.omega_max) if act is None else (act.omega_min, act.omega_max)
    for i, ax in enumerate(axs):
        for bound in limits:
            ax.axhline(bound, color="0.4", linestyle=":", linewidth=0.9)
        for r, c, lab in zip(rs, colors, labels, strict=True):
            ax.plot(r.t, r.rotor_commands[:, i], color=c, linewidth=0.6, alpha=0.5, drawstyle="steps-post")
            ax.plot(r.t, r.rotor_speeds[:, i], color=c, linewidth=_LINE_WIDTH, label=lab)
        ax.set_ylabel(f"rotor {i + 1} [rad/s]")
    _mark_onsets(axs, _onsets(rs[0].scenario, _t_max(rs)), axs[:1])
    _finish_time_axes(fig, axs, rs, axs[0])
    fig.tight_layout()
    return fig


def noise(noise: object, t: object, scenario: Scenario | None = None, title: str | None = None) -> Figure:
    """The noise applied to the six disturbance channels (Fig. 10): forces on x, y, z (N, left)
    and torques on phi, theta, psi (N m, right), 3 x 2 axes.

    ``noise`` is ``(n, 6)`` in :data:`~quadctl.model.labels.CHANNELS` order, row ``k`` held over
    ``[t_k, t_{k+1})``; ``t`` has ``n`` times, or ``n + 1`` (a flight's sample times: noise is
    drawn for every integrated period, not for the last sample), then the last is dropped. With
    ``scenario``, its disturbance onsets are marked too."""
    w = np.asarray(noise, dtype=float)
    tt = np.asarray(t, dtype=float)
    if w.ndim != 2 or w.shape[1] != 6:
        raise ParameterError(f"plot.noise: noise must have shape (n, 6), got {w.shape}")
    if tt.ndim != 1 or len(tt) not in (len(w), len(w) + 1) or len(w) == 0:
        raise ParameterError(f"plot.noise: t must have n or n + 1 = {len(w)} or {len(w) + 1} values, got {tt.shape}")
    tt = tt[: len(w)]
    fig, axes = _pyplot().subplots(3, 2, sharex=True, figsize=(12, 7), squeeze=False)
    if title is None:
        title = "Applied noise" + (f" - scenario {scenario.name}" if scenario is not None else "")
        if scenario is not None and scenario.noise is not None:
            title += f" (Gaussian, seed {scenario.noise.seed})"
    fig.suptitle(title)
    units = ("N", "N", "N", "N m", "N m", "N m")
    names = ("force x", "force y", "force z", r"torque $\phi$", r"torque $\theta$", r"torque $\psi$")
    axs = []
    for c in range(6):
        ax = axes[c % 3, c // 3]
        ax.plot(tt, w[:, c], color=f"C{c}", linewidth=0.5)
        ax.set_ylabel(f"{names[c]} [{units[c]}]")
        sd = float(np.std(w[:, c]))
        ax.text(
            0.99,
            0.95,
            f"sd = {sd:.3g} {units[c]}",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize=8,
            bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.85, "boxstyle": "round,pad=0.2"},
        )
        ax.grid(True, linewidth=0.4, alpha=0.5)
        axs.append(ax)
    for ax in axes[-1, :]:
        ax.set_xlabel(_TIME_LABEL)
    if len(tt) > 1:
        axes[0, 0].set_xlim(tt[0], tt[-1])
    onsets = _onsets(scenario, float(tt[-1]))
    _mark_onsets(axs, onsets, [axes[0, 0], axes[0, 1]])
    fig.tight_layout()
    return fig


FIGURES = {
    "path3d": path3d,
    "position_tracking": position_tracking,
    "position_errors": position_errors,
    "attitude_tracking": attitude_tracking,
    "control_inputs": control_inputs,
}
"""The result figures :func:`save_figures` writes, by file-name suffix."""


def save_figures(
    results: Results, out_dir: str | os.PathLike[str], prefix: str | None = None, dpi: int = 120
) -> list[Path]:
    """Write the five result figures of :data:`FIGURES` as PNG files ``<prefix>_<figure>.png``
    in ``out_dir`` (created if needed) and return their paths. ``prefix`` defaults to the first
    result's scenario name; either is made a safe file-name stem
    (:func:`~quadctl.model.labels.file_stem`), so that no name writes outside ``out_dir``. The
    figures are closed after saving."""
    rs = _as_list(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if prefix is None:
        prefix = rs[0].scenario.name
    stem = file_stem(prefix) if prefix else ""
    paths = []
    for name, make in FIGURES.items():
        fig = make(rs)
        path = out / (f"{stem}_{name}.png" if stem else f"{name}.png")
        try:
            fig.savefig(path, dpi=dpi)
        finally:
            _pyplot().close(fig)
        paths.append(path)
    return paths


def error_distributions(
    batches: Mapping[str, object],
    metrics: Sequence[str] = ("pos_rms_total", "pos_max_after_transient_total", "steady_state_pos_total"),
    title: str | None = None,
) -> Figure:
    """Distributions of metrics over the flights of Monte Carlo sweeps, one box per controller
    (``batches`` maps a label to a :class:`quadctl.batch.BatchResult`); flights that did not
    complete are left out and counted in the legend, and so are values that are not finite (a
    metric a flight does not define). The scale is logarithmic when every value left is
    positive, linear otherwise (a zero error cannot be drawn on a log scale)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 4.0), squeeze=False)
    labels = list(batches)
    for ax, key in zip(axes[0], metrics, strict=True):
        data, ticks = [], []
        for label in labels:
            table = batches[label].table  # type: ignore[attr-defined]
            ok = table["status"] == "completed"
            # A batch in which no flight got as far as metrics (every run refused) has no column.
            values = np.asarray(table[key][ok], dtype=float) if key in table else np.empty(0)
            data.append(values[np.isfinite(values)])
            ticks.append(f"{label}\n({int((~ok).sum())} failed)" if (~ok).any() else label)
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1), ticks)
        base = key.removesuffix("_total")
        ax.set_ylabel(f"{key.replace('_', ' ')} [{METRIC_UNITS.get(base, METRIC_UNITS.get(key, ''))}]")
        drawn = np.concatenate(data)
        if drawn.size and (drawn > 0).all():
            ax.set_yscale("log")
        elif not drawn.size:
            ax.text(0.5, 0.5, "no completed flight\ndefines this metric", transform=ax.transAxes, ha="center")
        ax.grid(True, which="both", alpha=0.3)
    n = max(len(b.table["index"]) for b in batches.values())  # type: ignore[attr-defined]
    fig.suptitle(title or f"error distributions over {n} flights")
    fig.tight_layout()
    return fig
