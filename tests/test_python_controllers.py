"""Controllers written in Python, flown on the Rust plant by ``quadctl.simulate``, the batch
functions and the command line (quadctl.flights.python_controllers, docs/own-controller.md).

The controllers are defined at module level so that the worker processes of a batch can
unpickle them (they import this module by name)."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest

import quadctl
from quadctl.cli import main
from quadctl.flights.python_controllers import load_controller

DOCS = Path(__file__).resolve().parent.parent / "docs" / "own-controller"
CASCADED_PID = f"{DOCS / 'cascaded_pid.py'}:CascadedPID"


def short(name: str = "paper-4.3", duration: float = 2.0) -> quadctl.Scenario:
    """The first ``duration`` seconds of a shipped scenario, without its step disturbances."""
    return quadctl.scenario(name).replace(duration=duration, disturbances=quadctl.Disturbances())


class Wrapped:
    """The core's own controller behind a Python object: the flight must be the built-in one."""

    def __init__(self, name: str = "rbfnn-intsmc", rate_hz: float = 1000.0) -> None:
        self.c = quadctl.Controller(name, rate_hz=rate_hz)
        self.rate_hz = rate_hz  # checked against the scenario's
        self.resets = 0

    def reset(self) -> None:
        self.c.reset()
        self.resets += 1

    def update(self, t, state, setpoint):
        u = self.c.update(t, state, setpoint)
        self.attitude_reference = self.c.diagnostics()["eta_r"]
        return u


class Hover:
    """A constant hover command, as a list (any 4 numbers will do)."""

    def __init__(self, scenario: quadctl.Scenario) -> None:
        self.thrust = scenario.params.m * scenario.params.g

    def update(self, t, state, setpoint):
        return [self.thrust, 0.0, 0.0, 0.0]


class RaisesAt:
    """Hover until ``t_fail``, then raise."""

    def __init__(self, t_fail: float = 0.25) -> None:
        self.t_fail = t_fail

    def update(self, t, state, setpoint):
        if t >= self.t_fail:
            raise ZeroDivisionError("the gain schedule ran out")
        return np.array([0.74 * 9.81, 0.0, 0.0, 0.0])


class Returns:
    """Hover, then return ``bad`` from period ``k_bad`` on."""

    def __init__(self, bad: object, k_bad: int = 7) -> None:
        self.bad, self.k_bad, self.k = bad, k_bad, 0

    def reset(self) -> None:
        self.k = 0

    def update(self, t, state, setpoint):
        self.k += 1
        return self.bad if self.k > self.k_bad else (0.74 * 9.81, 0.0, 0.0, 0.0)


def hover_factory():
    """A factory without arguments."""
    return Hover(quadctl.scenario("paper-4.3"))


def fails_on_heavy(scenario: quadctl.Scenario):
    """A factory: a controller that raises on vehicles heavier than 0.8 kg, else the PID."""
    if scenario.params.m > 0.8:
        return RaisesAt(0.1)
    return load_controller(CASCADED_PID)(scenario)


def test_a_python_object_around_the_core_controller_flies_the_built_in_flight_bit_for_bit():
    s = short()
    built_in = quadctl.simulate(s)
    wrapped = Wrapped()
    mine = quadctl.simulate(s, controller=wrapped)
    assert mine.controller == "Wrapped" and mine.completed and wrapped.resets == 1
    assert np.array_equal(mine.t, built_in.t)
    assert np.array_equal(mine.state, built_in.state)
    assert np.array_equal(mine.control, built_in.control)
    # Position references and the reported attitude command are those of the built-in flight.
    assert np.array_equal(mine.reference[:, :6], built_in.reference[:, :6])
    assert np.array_equal(mine.rotor_commands, built_in.rotor_commands)
    for key in ("pos_rms_total", "pos_max_total", "control_effort", "chattering", "recovery"):
        assert mine.metrics[key] == built_in.metrics[key], key
    # Flying it again starts from reset: the same flight.
    again = quadctl.simulate(s, controller=wrapped)
    assert wrapped.resets == 2 and np.array_equal(again.state, mine.state)


class WrappedForVehicle:
    """A built-in controller for a vehicle with rotors behind a Python object."""

    def __init__(self, name: str, vehicle: str, rate_hz: float) -> None:
        self.c = quadctl.Controller(name, vehicle=vehicle, rate_hz=rate_hz)

    def reset(self) -> None:
        self.c.reset()

    def update(self, t, state, setpoint):
        return self.c.update(t, state, setpoint)


def test_on_rotors_a_python_controller_goes_through_the_same_allocation_and_plant():
    """SE3 for the Crazyflie, built in and behind a Python object: the wrapper's output is
    allocated to the rotors once more, which changes it only by rounding."""
    s = quadctl.scenario("crazyflie-helix").replace(duration=5.0)
    built_in = quadctl.simulate(s, controller="se3")
    mine = quadctl.simulate(s, controller=WrappedForVehicle("se3", "crazyflie", s.rate_hz))
    assert built_in.completed and mine.completed
    assert np.abs(mine.state - built_in.state).max() < 1e-9
    assert np.abs(mine.rotor_commands - built_in.rotor_commands).max() < 1e-6  # rad/s, of ~1800
    assert np.abs(mine.rotor_speeds - built_in.rotor_speeds).max() < 1e-6
    v = quadctl.vehicle("crazyflie")
    assert (mine.rotor_commands <= v.actuators.omega_max).all() and (mine.rotor_commands >= 0).all()


def test_on_rotors_an_impossible_command_is_allocated_to_what_the_rotors_make():
    s = quadctl.scenario("crazyflie-helix").replace(duration=0.01)
    mg = s.params.m * s.params.g
    r = quadctl.simulate(s, controller=Returns((mg, 1.0, 0.0, 0.0), k_bad=0))  # 1 N m of roll
    v = quadctl.vehicle("crazyflie")
    assert ((r.rotor_commands >= 0) & (r.rotor_commands <= v.actuators.omega_max)).all()
    # The flight records what the rotors make: roll first, so two rotors at the top speed and
    # two stopped, which also sets the thrust.
    b, top = s.params.b, v.actuators.omega_max
    assert 0 < r.control[0, 1] < 0.01 and r.control[0, 0] == pytest.approx(2 * b * top**2, rel=1e-9)
    assert sorted(r.rotor_commands[0]) == pytest.approx([0.0, 0.0, top, top])


def test_the_worked_example_reproduces_the_table_of_own_controller_md():
    pid = load_controller(CASCADED_PID)
    s = quadctl.scenario("paper-4.3")
    assert isinstance(pid(s), quadctl.ControllerProtocol)
    r = quadctl.simulate(s, controller=pid)
    assert r.completed and r.controller == "CascadedPID" and len(r.t) == 45_001
    m = r.metrics
    # The table of docs/own-controller.md (3 significant digits).
    assert f"{m['pos_rms_total']:.3g}" == "0.0311"
    assert f"{m['steady_state_pos_total']:.3g}" == "0.0121"
    assert f"{m['att_rms_total']:.3g}" == "0.0175"
    # It reports its attitude command: the attitude reference follows it, not the feedforward.
    assert np.abs(r.reference[:, 3:5]).max() > 0.5  # it leans ~34 degrees into the 5 N steps
    assert np.abs(r.error[5000:, 3:5]).max() < 0.1


def test_plots_take_a_python_controllers_flight():
    pytest.importorskip("matplotlib")
    r = quadctl.simulate(short(duration=0.5), controller=Hover)
    fig = quadctl.plot.position_errors([r, quadctl.simulate(short(duration=0.5))])
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["Hover", "rbfnn-intsmc"]


def test_without_an_attitude_reference_the_flight_records_the_feedforward_attitude():
    s = short()  # psi_r = pi/3 on the helix
    r = quadctl.simulate(s, controller=Hover)
    g = s.params.g
    sp = r.setpoints
    a = sp[:, 6:9] + [0.0, 0.0, g]
    # Thrust along a, yaw psi_r: tan(theta) = (a_x cos psi + a_y sin psi) / a_z for small tilts.
    psi = sp[:, 9]
    assert np.array_equal(r.reference[:, 5], psi)
    theta = np.arctan2(a[:, 0] * np.cos(psi) + a[:, 1] * np.sin(psi), a[:, 2])
    assert np.abs(r.reference[:, 4] - theta).max() < 1e-6
    assert np.array_equal(r.reference[:, 11], sp[:, 10])


def test_an_exception_ends_the_flight_as_failed_with_the_data_up_to_then():
    s = short()
    r = quadctl.simulate(s, controller=RaisesAt(0.25))
    assert r.status == "failed"
    assert "RaisesAt.update raised ZeroDivisionError: the gain schedule ran out at period 250 (t = 0.25 s)" in r.message
    assert "[test_python_controllers.py:" in r.message  # where it was raised
    assert len(r.t) == 250 and r.t_end == pytest.approx(0.249) and r.t[-1] == pytest.approx(0.249)
    assert np.isfinite(r.state).all() and r.metrics["pos_rms_total"] > 0


@pytest.mark.parametrize(
    ("bad", "says"),
    [
        ([1.0, 2.0, 3.0], "returned 3 values at period 7 (t = 0.007 s)"),
        (np.zeros((4, 1)), "returned an array of shape (4, 1) at period 7"),
        (np.zeros(5, dtype=np.float32), "returned an array of shape (5,) at period 7"),
        (None, "returned a NoneType at period 7"),
        (["a", 0, 0, 0], "returned a str as output[0] at period 7"),
        (np.array([7.2, 0.0, np.nan, 0.0]), "returned a non-finite output[2] (tau2) = nan at period 7 (t = 0.007 s)"),
        ((7.2, 0.0, 0.0, math.inf), "returned a non-finite output[3] (tau3) = inf at period 7"),
    ],
)
def test_a_wrong_shape_or_a_non_finite_output_is_an_error_naming_the_period(bad, says):
    with pytest.raises(quadctl.ControllerOutputError, match="Returns.update " + _re(says)) as info:
        quadctl.simulate(short(), controller=Returns(bad))
    assert isinstance(info.value, quadctl.ParameterError)
    flown = info.value.result
    assert flown.status == "failed" and len(flown.t) == 7 and flown.t_end == pytest.approx(0.006)


def _re(text: str) -> str:
    import re

    return re.escape(text)


def test_other_numeric_outputs_are_converted():
    for out in (np.array([7.2594, 0, 0, 0], dtype=np.float32), np.array([7, 0, 0, 0]), (7.2594, 0, 0, 0)):
        r = quadctl.simulate(short(duration=0.05), controller=Returns(out, k_bad=0))
        assert r.completed and np.array_equal(r.control[0], np.asarray(out, dtype=np.float64))


def test_a_bad_attitude_reference_is_an_error():
    class Bad(Hover):
        attitude_reference = (0.0, 0.0)

    with pytest.raises(
        quadctl.ControllerOutputError, match=r"Bad.attitude_reference is not 3 finite numbers.*period 0"
    ):
        quadctl.simulate(short(), controller=Bad)


def test_reset_is_called_before_the_flight_and_its_exception_fails_it():
    class BadReset(Hover):
        def reset(self):
            raise RuntimeError("no calibration")

    r = quadctl.simulate(short(), controller=BadReset)
    assert r.status == "failed" and len(r.t) == 0
    assert r.message.startswith("BadReset.reset raised RuntimeError: no calibration before the first period")


def test_keyboard_interrupt_in_update_reaches_the_caller():
    class Stop(Hover):
        def update(self, t, state, setpoint):
            if t > 0.1:
                raise KeyboardInterrupt
            return super().update(t, state, setpoint)

    with pytest.raises(KeyboardInterrupt):
        quadctl.simulate(short(), controller=Stop)


def test_factories_classes_and_checks():
    s = short(duration=0.1)
    assert quadctl.simulate(s, controller=hover_factory).controller == "Hover"
    assert quadctl.simulate(s, controller=functools.partial(Hover, s)).controller == "Hover"
    assert quadctl.simulate(s, controller=Hover).completed  # a class that takes scenario=
    with pytest.raises(quadctl.ParameterError, match="built for rate_hz = 500, but scenario 'paper-4.3' runs at"):
        quadctl.simulate(s, controller=Wrapped(rate_hz=500.0))
    with pytest.raises(quadctl.ParameterError, match="returned a int, which has no update"):
        quadctl.simulate(s, controller=lambda: 3)
    with pytest.raises(quadctl.ParameterError, match="Rust plant"):
        quadctl.simulate(s, controller=Hover, backend="reference")
    with pytest.raises(quadctl.ParameterError, match="controller must be one of"):
        quadctl.simulate(s, controller="pid")


def same_metrics(a: dict, b: dict) -> bool:
    """Bit-equal metrics (NaN where undefined, e.g. after-transient metrics of a short flight)."""
    ra, rb = quadctl.batch.metrics_row(a), quadctl.batch.metrics_row(b)
    return list(ra) == list(rb) and np.array_equal(list(ra.values()), list(rb.values()), equal_nan=True)


def test_a_batch_in_worker_processes_is_bit_identical_to_single_flights():
    scenarios = [short(duration=1.0).replace(params={"m": m}) for m in (0.6, 0.74, 0.9, 0.7)]
    pid = load_controller(CASCADED_PID)
    one = quadctl.batch.simulate(scenarios, controller=pid, workers=1, record="full")
    two = quadctl.batch.simulate(scenarios, controller=pid, workers=2, record="full")
    assert list(two.table["controller"]) == ["CascadedPID"] * 4
    assert list(two.table["status"]) == ["completed"] * 4
    for a, b, s in zip(one.results, two.results, scenarios, strict=True):
        alone = quadctl.simulate(s, controller=pid)
        assert np.array_equal(a.state, b.state) and np.array_equal(b.state, alone.state)
        assert same_metrics(b.metrics, alone.metrics)
    for key in one.table:
        assert np.array_equal(one.table[key], two.table[key], equal_nan=one.table[key].dtype != object), key


def test_a_batch_mixes_names_and_python_controllers_and_keeps_failures_in_their_rows():
    s = short(duration=1.0)
    r = quadctl.batch.simulate(
        [s, s, s, s], controller=["rbfnn-intsmc", Hover, RaisesAt(0.5), Returns([1.0])], workers=2
    )
    assert list(r.table["controller"]) == ["rbfnn-intsmc", "Hover", "RaisesAt", "Returns"]
    assert list(r.table["status"]) == ["completed", "completed", "failed", "failed"]
    assert r.table["t_end"][2] == pytest.approx(0.499)
    assert "raised ZeroDivisionError" in r.table["message"][2]
    assert "returned 1 values at period 7" in r.table["message"][3]
    alone = quadctl.simulate(s)
    assert r.table["pos_rms_total"][0] == alone.metrics["pos_rms_total"]
    assert list(r.failed) == [2, 3]


def test_monte_carlo_with_a_python_factory_in_processes_matches_one_process(tmp_path):
    s = short(duration=1.0)
    vary = {"params.m": ("uniform", 0.6, 1.0)}
    one = quadctl.batch.monte_carlo(s, 6, vary=vary, seed=3, workers=1, controller=fails_on_heavy, chunk_size=4)
    two = quadctl.batch.monte_carlo(
        s, 6, vary=vary, seed=3, workers=2, controller=fails_on_heavy, chunk_size=4, out_dir=tmp_path / "sweep"
    )
    for key in one.table:
        assert np.array_equal(one.table[key], two.table[key], equal_nan=one.table[key].dtype != object), key
    heavy = one.table["params.m"] > 0.8
    assert heavy.any() and (~heavy).any()
    assert (one.table["status"][heavy] == "failed").all() and (one.table["status"][~heavy] == "completed").all()
    manifest = json.loads((tmp_path / "sweep" / "manifest.json").read_text())["settings"]
    assert manifest["controller"] == "python test_python_controllers.fails_on_heavy"
    # A resumed sweep reads its chunks back.
    again = quadctl.batch.monte_carlo(
        s, 6, vary=vary, seed=3, workers=2, controller=fails_on_heavy, chunk_size=4, out_dir=tmp_path / "sweep"
    )
    assert np.array_equal(again.table["pos_rms_total"], two.table["pos_rms_total"], equal_nan=True)


def test_an_unpicklable_controller_needs_one_worker():
    class Local(Hover):
        pass

    scenarios = [short(duration=0.2)] * 2
    with pytest.raises(quadctl.ParameterError, match="cannot be pickled.*workers=1"):
        quadctl.batch.simulate(scenarios, controller=Local, workers=2)
    assert list(quadctl.batch.simulate(scenarios, controller=Local, workers=1).table["status"]) == ["completed"] * 2


def test_the_command_line_flies_module_colon_class(tmp_path, capsys, monkeypatch):
    from quadctl.model.scenario_files import scenario_to_toml

    (tmp_path / "short.toml").write_text(scenario_to_toml(short(duration=1.0).replace(name="short")))
    (tmp_path / "my_hover.py").write_text(
        "class MyHover:\n"
        "    def __init__(self, scenario):\n"
        "        self.u = [scenario.params.m * scenario.params.g, 0, 0, 0]\n"
        "    def update(self, t, state, setpoint):\n"
        "        return self.u\n"
    )
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    args = ["run", "short.toml", "--controller", "my_hover:MyHover", "--controller", CASCADED_PID]
    assert main([*args, "--controller", "rbfnn-intsmc", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "MyHover" in printed and "CascadedPID" in printed
    for name in ("MyHover", "CascadedPID", "rbfnn-intsmc"):
        doc = json.loads((out / f"short_{name}.json").read_text())
        assert doc["status"] == "completed" and doc["controller"] == name
    assert main(["run", "short.toml", "--controller", "my_hover:Nope", "--out", str(out)]) == 2
    assert "has no 'Nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["run", "short.toml", "--controller", "pid"])


def test_the_sweep_command_flies_a_python_controller_in_worker_processes(tmp_path, capsys):
    from quadctl.model.scenario_files import scenario_to_toml

    # 6 s: the summary plot needs the metrics after the 5 s transient.
    (tmp_path / "short.toml").write_text(scenario_to_toml(short(duration=6.0).replace(name="short")))
    out = tmp_path / "sweep"
    args = ["sweep", str(tmp_path / "short.toml"), "--n", "4", "--workers", "2", "--controller", CASCADED_PID]
    assert main([*args, "--vary", "initial_state.x=uniform:0.4:0.6", "--out", str(out)]) == 0
    assert "CascadedPID: 4 flights, 0 did not complete" in capsys.readouterr().out
    manifest = json.loads((out / "chunks" / "CascadedPID" / "manifest.json").read_text())["settings"]
    assert manifest["controller"] == "python cascaded_pid.CascadedPID"
    table = (out / "short_CascadedPID.csv").read_text().splitlines()
    assert len(table) == 5 and table[0].startswith("index,controller,status")
    assert len({row.split(",")[5] for row in table[1:]}) == 4  # four different flights
    assert (out / "short_summary.png").exists()
