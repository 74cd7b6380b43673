"""Figures (quadctl.plot) on synthetic results: structure, labels, overlays, onset marks, PNG files."""

from __future__ import annotations

import dataclasses

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure

from quadctl import plot
from quadctl.errors import ParameterError
from quadctl.flights.result import SimResult
from quadctl.model.scenario import Disturbances, Harmonic, Scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ONSETS = {"x": 0.5, "phi": 1.0, "theta": 1.0}  # two channels at the same time share one line


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def scenario() -> Scenario:
    magnitude = tuple(5.0 if c in ONSETS else 0.0 for c in ("x", "y", "z", "phi", "theta", "psi"))
    onset = tuple(ONSETS.get(c, 0.0) for c in ("x", "y", "z", "phi", "theta", "psi"))
    return Scenario(
        name="t",
        trajectory=Harmonic(omega=0.1),
        initial_state=(0.0,) * 12,
        duration=2.0,
        disturbances=Disturbances(magnitude=magnitude, onset=onset),
    )


def make_result(controller: str = "ctrl-a", offset: float = 0.0, n: int = 201) -> SimResult:
    t = np.arange(n) * 0.01
    ref = np.zeros((n, 12))
    ref[:, 0], ref[:, 1], ref[:, 2] = np.cos(t), np.sin(t), 1.0 + 0.1 * t
    ref[:, 3], ref[:, 4], ref[:, 5] = 0.05 * np.sin(3 * t), 0.05 * np.cos(3 * t), 0.2 * t
    state = ref.copy()
    state[:, 0:6] += offset * np.exp(-t)[:, None]
    control = np.zeros((n, 4))
    control[:, 0] = 0.74 * 9.81 + offset
    control[:, 1:] = offset * np.sin(t)[:, None]
    return SimResult(
        scenario=scenario(),
        controller=controller,
        backend="python",
        t=t,
        state=state,
        reference=ref,
        control=control,
        diagnostics={},
        status="completed",
        t_end=float(t[-1]),
    )


def labelled_lines(ax) -> list[str]:
    return [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def vertical_line_times(ax) -> set[float]:
    out = set()
    for ln in ax.get_lines():
        x = np.asarray(ln.get_xdata(), dtype=float)
        if len(x) == 2 and x[0] == x[1] and ln.get_label().startswith("_"):
            out.add(float(x[0]))
    return out


TIME_FIGURES = [
    # function, number of axes, unit each y label must show (in axis order)
    (plot.position_tracking, 3, ["[m]"] * 3),
    (plot.position_errors, 3, ["[m]"] * 3),
    (plot.attitude_tracking, 6, ["[rad]"] * 6),
    (plot.control_inputs, 4, ["[N]", "[N m]", "[N m]", "[N m]"]),
]


@pytest.mark.parametrize(("func", "n_axes", "units"), TIME_FIGURES, ids=[f[0].__name__ for f in TIME_FIGURES])
def test_time_figures_structure_and_labels(func, n_axes, units):
    fig = func(make_result())
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == n_axes
    for ax, unit in zip(axes, units, strict=True):
        assert unit in ax.get_ylabel()
    xlabels = [ax.get_xlabel() for ax in axes if ax.get_xlabel()]
    assert xlabels and all("[s]" in x for x in xlabels)
    assert fig.get_suptitle()
    assert any(ax.get_legend() is not None for ax in axes)


@pytest.mark.parametrize(("func", "n_axes", "units"), TIME_FIGURES, ids=[f[0].__name__ for f in TIME_FIGURES])
def test_time_figures_mark_disturbance_onsets(func, n_axes, units):
    fig = func(make_result())
    for ax in fig.get_axes():
        assert vertical_line_times(ax) == {0.5, 1.0}
    texts = [t.get_text() for ax in fig.get_axes() for t in ax.texts]
    assert any(r"\xi x" in s for s in texts)
    assert any(r"\eta 1" in s and r"\eta 2" in s for s in texts)  # merged label at t = 1 s


@pytest.mark.parametrize(
    ("func", "with_reference"),
    [(plot.position_tracking, True), (plot.attitude_tracking, True), (plot.position_errors, False)],
)
def test_overlay_gives_one_line_per_result_plus_one_reference(func, with_reference):
    results = [make_result("ctrl-a", 0.0), make_result("ctrl-b", 0.3), make_result("ctrl-c", -0.2)]
    fig = func(results)
    ax = fig.get_axes()[0]
    names = labelled_lines(ax)
    expected = ["ctrl-a", "ctrl-b", "ctrl-c"] + (["reference"] if with_reference else [])
    assert sorted(names) == sorted(expected)
    if with_reference:
        (ref,) = [ln for ln in ax.get_lines() if ln.get_label() == "reference"]
        assert ref.get_linestyle() == "--"
        assert matplotlib.colors.to_hex(ref.get_color()) == "#000000"
        result_lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("ctrl")]
        colours = {matplotlib.colors.to_hex(ln.get_color()) for ln in result_lines}
        assert len(colours) == 3 and "#000000" not in colours
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert set(expected) <= set(legend)


def test_control_inputs_overlay():
    fig = plot.control_inputs([make_result("ctrl-a"), make_result("ctrl-b", 0.1)])
    for ax in fig.get_axes()[1:]:
        assert sorted(labelled_lines(ax)) == ["ctrl-a", "ctrl-b"]
    top = labelled_lines(fig.get_axes()[0])
    assert "ctrl-a" in top and "ctrl-b" in top and any("hover" in s for s in top)


def test_attitude_draws_each_differing_reference():
    a = make_result("ctrl-a")
    ref = a.reference.copy()
    ref[:, 3] *= 2.0
    b = dataclasses.replace(make_result("ctrl-b", 0.1), reference=ref)
    fig = plot.attitude_tracking([a, b])
    names = labelled_lines(fig.get_axes()[0])
    assert sorted(names) == ["ctrl-a", "ctrl-b", "reference (ctrl-a)", "reference (ctrl-b)"]


def test_labels_tell_apart_same_controller_and_diverged_runs():
    a = make_result("same")
    b = dataclasses.replace(make_result("same", 0.2), backend="rust", status="diverged", t_end=1.5)
    names = labelled_lines(plot.position_tracking([a, b]).get_axes()[0])
    assert len(set(names)) == 3
    assert any("diverged" in s for s in names)


def test_path3d():
    fig = plot.path3d([make_result("ctrl-a"), make_result("ctrl-b", 0.2)])
    assert isinstance(fig, Figure)
    (ax,) = fig.get_axes()
    assert ax.name == "3d"
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]" and ax.get_zlabel() == "z [m]"
    assert sorted(labelled_lines(ax)) == ["ctrl-a", "ctrl-b", "reference"]
    assert ax.get_title()
    texts = " ".join(t.get_text() for t in ax.texts)
    assert r"\xi x" in texts and r"\eta 1" in texts


def test_noise_figure():
    rng = np.random.default_rng(0)
    t = np.arange(201) * 0.01
    w = rng.normal(size=(200, 6))
    fig = plot.noise(w, t, scenario=scenario())  # n + 1 times: the last is dropped
    axes = fig.get_axes()
    assert len(axes) == 6
    ylabels = [ax.get_ylabel() for ax in axes]
    assert sum("[N]" in s for s in ylabels) == 3
    assert sum("[N m]" in s for s in ylabels) == 3
    for j, ax in enumerate(axes):  # row-major 3 x 2: forces on the left, torques on the right
        c = j // 2 + 3 * (j % 2)
        assert ("force" if c < 3 else "torque") in ax.get_ylabel()
        (line,) = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 200]
        assert np.array_equal(line.get_ydata(), w[:, c])
        assert vertical_line_times(ax) == {0.5, 1.0}
    assert fig.get_suptitle()
    assert isinstance(plot.noise(w, t[:200]), Figure)  # n times, no scenario


@pytest.mark.parametrize(
    ("noise", "t"),
    [(np.zeros((10, 5)), np.arange(10.0)), (np.zeros((10, 6)), np.arange(12.0)), (np.zeros(6), np.arange(1.0))],
)
def test_noise_rejects_bad_shapes(noise, t):
    with pytest.raises(ParameterError):
        plot.noise(noise, t)


@pytest.mark.parametrize("func", [plot.path3d, plot.position_tracking, plot.control_inputs])
def test_no_results_is_an_error(func):
    with pytest.raises(ParameterError):
        func([])
    with pytest.raises(ParameterError):
        func(["not a result"])


def test_save_figures_writes_png_files(tmp_path):
    out = tmp_path / "figs" / "nested"
    paths = plot.save_figures([make_result("ctrl-a"), make_result("ctrl-b", 0.2)], out, "ex41")
    assert [p.name for p in paths] == [f"ex41_{name}.png" for name in plot.FIGURES]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG_SIGNATURE
        assert len(data) > 5000
    import matplotlib.pyplot as plt

    assert plt.get_fignums() == []  # the figures were closed


def test_save_figures_default_prefix_is_the_scenario_name(tmp_path):
    paths = plot.save_figures(make_result(), tmp_path, dpi=60)
    assert len(paths) == 5
    assert all(p.name.startswith("t_") and p.read_bytes()[:8] == PNG_SIGNATURE for p in paths)


def _batch(values: list[float], status: list[str]):
    from quadctl.studies.batch import BatchResult

    return BatchResult({"index": np.arange(len(values)), "status": np.array(status), "pos_rms_total": np.array(values)})


@pytest.mark.parametrize(
    ("batches", "scale", "boxed"),
    [
        # Completed flights with positive errors: a log scale; the lost sweep's box is empty.
        (
            {"a": _batch([1e-3, 2e-3, 4e-3], ["completed"] * 3), "b": _batch([np.nan] * 2, ["diverged"] * 2)},
            "log",
            [3, 0],
        ),
        # Every flight lost: nothing to draw, and no log scale to fail on.
        ({"a": _batch([np.nan] * 3, ["diverged"] * 3)}, "linear", [0]),
        # A completed flight that does not define the metric is left out.
        ({"a": _batch([np.nan, 1e-3, 3e-3], ["completed"] * 3)}, "log", [2]),
        # A zero error cannot go on a log scale.
        ({"a": _batch([0.0, 1e-3], ["completed"] * 2)}, "linear", [2]),
    ],
)
def test_error_distributions_draw_what_is_defined(batches, scale, boxed, tmp_path):
    fig = plot.error_distributions(batches, metrics=("pos_rms_total",))
    ax = fig.axes[0]
    assert ax.get_yscale() == scale
    assert len(ax.get_xticklabels()) == len(boxed)
    # The axis spans every value drawn: the finite values of the completed flights.
    lo, hi = ax.get_ylim()
    for (label, batch), n in zip(batches.items(), boxed, strict=True):
        values = batch.table["pos_rms_total"][batch.table["status"] == "completed"]
        kept = values[np.isfinite(values)]
        assert kept.size == n, label
        assert ((kept >= lo) & (kept <= hi)).all(), label
    fig.savefig(tmp_path / "d.png")
    assert (tmp_path / "d.png").read_bytes().startswith(PNG_SIGNATURE)
