"""Flights you can watch (quadctl.analysis.animation): the vehicle is drawn where it is and as it
is turned, the animation has the frames its rate and speed ask for, and bad input is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadctl
from quadctl.analysis.animation import FlightView, animate, frame_times
from quadctl.cli import main
from quadctl.io import scenario_to_toml
from quadctl.reference import rotation_matrix

Image = pytest.importorskip("PIL.Image")
pytest.importorskip("matplotlib")


def red_pixels(frame: np.ndarray) -> np.ndarray:
    """``(k, 2)`` (column, row) of the pixels drawn in the nose colour (nothing else is red)."""
    r, g, b = (frame[:, :, i].astype(int) for i in range(3))
    rows, cols = np.nonzero((r > 150) & (g < 110) & (b < 110))
    return np.stack([cols, rows], axis=1).astype(float)


def short_flight(duration: float = 1.0, **changes) -> quadctl.SimResult:
    s = quadctl.scenario("paper-4.1").replace(duration=duration, disturbances=quadctl.Disturbances(), **changes)
    return quadctl.simulate(s)


@pytest.fixture(scope="module")
def view():
    v = FlightView(((-1.0, -1.0, 0.0), (1.0, 1.0, 2.0)), arm=0.2, layout="+", scale=1.0)
    yield v
    v.close()


@pytest.mark.parametrize("position", [(-0.6, -0.5, 0.4), (0.0, 0.0, 1.0), (0.7, 0.6, 1.6)])
def test_the_vehicle_is_drawn_where_it_is(view, position):
    view.draw(position, (0.0, 0.0, 0.0))
    frame = view.rgb_array()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    red = red_pixels(frame)
    assert len(red) > 20
    centre = np.array(view.pixel(position))
    nose = np.array(view.pixel(np.add(position, (0.2, 0.0, 0.0))))
    reach = np.linalg.norm(nose - centre) * (1 + 0.4) + 3  # arm and rotor, in pixels
    assert np.linalg.norm(red - centre, axis=1).max() < reach
    # the red (nose) arm and rotor lie toward the body's x axis, not the other way
    tail = np.array(view.pixel(np.subtract(position, (0.2, 0.0, 0.0))))
    mid = red.mean(axis=0)
    assert np.linalg.norm(mid - nose) < np.linalg.norm(mid - tail)


@pytest.mark.parametrize("attitude", [(0.0, 0.0, math.pi), (0.0, 0.0, math.pi / 2), (0.5, 0.0, 0.0), (0.0, -0.6, 0.3)])
def test_the_vehicle_is_drawn_as_it_is_turned(view, attitude):
    """The nose (body x, rotated by eq. 2) is where the red arm is drawn, whatever the attitude."""
    p = np.array([0.0, 0.0, 1.0])
    view.draw(p, attitude)
    mid = red_pixels(view.rgb_array()).mean(axis=0)
    nose_dir = rotation_matrix(attitude)[:, 0] * 0.2
    toward = np.array(view.pixel(p + nose_dir))
    away = np.array(view.pixel(p - nose_dir))
    assert np.linalg.norm(mid - toward) < np.linalg.norm(mid - away)


def test_an_x_vehicle_has_two_nose_arms():
    v = FlightView(((-1.0, -1.0, 0.0), (1.0, 1.0, 2.0)), arm=0.2, layout="x", scale=1.0)
    v.draw((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    red = red_pixels(v.rgb_array())
    left, right = (np.array(v.pixel((0.2 * math.cos(a), 0.2 * math.sin(a), 1.0))) for a in (math.pi / 4, -math.pi / 4))
    near_left = np.linalg.norm(red - left, axis=1) < np.linalg.norm(red - right, axis=1)
    assert 0.25 < near_left.mean() < 0.75  # red on both front rotors
    v.close()


def test_frames_follow_the_rate_and_speed_in_simulated_time():
    r = short_flight(1.0)
    times, index = frame_times(r, fps=10, speed=1.0)
    assert len(times) == 11 and times[-1] == pytest.approx(1.0)
    assert np.all(r.t[index] <= times + 1e-9) and np.all(times - r.t[index] < 1e-3)
    times2, _ = frame_times(r, fps=10, speed=2.0)
    assert len(times2) == 6 and times2[1] == pytest.approx(0.2)


def test_the_gif_has_the_frames_and_size_asked_for(tmp_path):
    r = short_flight(1.0)
    path = animate(r, tmp_path / "flight.gif", fps=10, speed=1.0, trail=0.5)
    with Image.open(path) as im:
        assert im.n_frames == 11 and im.size == (480, 360)
        first = np.asarray(im.convert("RGB"))
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert (first != last).any()
    path = animate(r, tmp_path / "fast.gif", fps=10, speed=2.0, size=(320, 240))
    with Image.open(path) as im:
        assert im.n_frames == 6 and im.size == (320, 240)


def test_animate_names_its_file_after_the_flight(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = short_flight(0.2)
    assert animate(r, fps=10).name == "paper-4.1_rbfnn-intsmc.gif"
    assert (tmp_path / "paper-4.1_rbfnn-intsmc.gif").is_file()


def test_animate_refuses_what_it_cannot_show(tmp_path):
    s = quadctl.scenario("paper-4.1").replace(duration=0.2, disturbances=quadctl.Disturbances())
    metrics_only = quadctl.simulate(s, record="metrics")
    with pytest.raises(quadctl.ParameterError, match="no samples"):
        animate(metrics_only, tmp_path / "a.gif")
    r = quadctl.simulate(s)
    with pytest.raises(quadctl.ParameterError, match=r"\.gif or \.mp4"):
        animate(r, tmp_path / "a.png")
    with pytest.raises(quadctl.ParameterError, match="fps"):
        animate(r, tmp_path / "a.gif", fps=0)
    with pytest.raises(quadctl.ParameterError, match="speed"):
        animate(r, tmp_path / "a.gif", speed=float("nan"))
    with pytest.raises(quadctl.ParameterError, match="size"):
        animate(r, tmp_path / "a.gif", size=(0, 10))
    with pytest.raises(quadctl.ParameterError, match="SimResult"):
        animate("flight", tmp_path / "a.gif")
    assert not list(tmp_path.iterdir())


def test_mp4_without_ffmpeg_says_so(tmp_path):
    import matplotlib

    r = short_flight(0.2)
    with matplotlib.rc_context({"animation.ffmpeg_path": str(tmp_path / "no-ffmpeg-here")}):
        with pytest.raises(quadctl.ParameterError, match="needs ffmpeg"):
            animate(r, tmp_path / "flight.mp4")


def test_run_animate_writes_and_lists_the_gif(tmp_path, capsys):
    s = quadctl.scenario("paper-4.1").replace(name="short", duration=0.5, disturbances=quadctl.Disturbances())
    (tmp_path / "short.toml").write_text(scenario_to_toml(s))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "short.toml"), "--animate", "--fps", "10", "--out", str(out)]) == 0
    gif = out / "short_rbfnn-intsmc.gif"
    assert f"  {gif}" in capsys.readouterr().out.splitlines()
    with Image.open(gif) as im:
        assert im.n_frames == 6 and im.size == (480, 360)
