"""The ``quadctl`` command line: what it writes and what it prints, and its errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import quadctl
from quadctl.cli import main


def test_run_writes_arrays_metrics_and_figures(tmp_path, capsys):
    code = main(
        ["run", "paper-4.1", "--controller", "rbfnn-intsmc", "--controller", "pd-intsmc", "--out", str(tmp_path)]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "rbfnn-intsmc" in printed and "pd-intsmc" in printed
    for c in ("rbfnn-intsmc", "pd-intsmc"):
        data = np.load(tmp_path / f"paper-4.1_{c}.npz")
        assert data["state"].shape == (40001, 12) and data["control"].shape == (40001, 4)
        doc = json.loads((tmp_path / f"paper-4.1_{c}.json").read_text())
        assert doc["status"] == "completed" and doc["controller"] == c
        assert doc["metrics"]["pos_rms_total"] > 0
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 5 and all(p.startswith("paper-4.1_") for p in pngs)


def test_run_a_users_file_with_the_reference_backend(tmp_path):
    import quadctl
    from quadctl.model.scenario_files import scenario_to_toml

    s = quadctl.scenario("paper-4.3").replace(name="mine", duration=1.0, disturbances=quadctl.Disturbances())
    path = tmp_path / "mine.toml"
    path.write_text(scenario_to_toml(s))
    assert main(["run", str(path), "--backend", "reference", "--out", str(tmp_path / "out")]) == 0
    doc = json.loads((tmp_path / "out" / "mine_rbfnn-intsmc.json").read_text())
    assert doc["backend"] == "reference" and doc["status"] == "completed"


def test_run_flies_se3_and_reports_a_divergence(tmp_path, capsys):
    """``--controller se3`` on a shipped scenario: SE3 loses the paper's 5 N m roll step at 10 s
    (docs/controllers.md), and the run says so and still writes the data up to then."""
    assert main(["run", "paper-4.3", "--controller", "se3", "--out", str(tmp_path)]) == 0
    assert "se3: diverged" in capsys.readouterr().err
    doc = json.loads((tmp_path / "paper-4.3_se3.json").read_text())
    assert doc["controller"] == "se3" and doc["status"] == "diverged" and 10.0 < doc["t_end"] < 10.12
    assert np.load(tmp_path / "paper-4.3_se3.npz")["state"].shape[0] == round(doc["t_end"] * 1000) + 1


def test_run_csv_writes_every_sample(tmp_path):
    import quadctl
    from quadctl.io import load_csv
    from quadctl.model.scenario_files import scenario_to_toml

    s = quadctl.scenario("paper-4.1").replace(name="short", duration=0.5, disturbances=quadctl.Disturbances())
    (tmp_path / "short.toml").write_text(scenario_to_toml(s))
    assert main(["run", str(tmp_path / "short.toml"), "--csv", "--out", str(tmp_path / "out")]) == 0
    back = load_csv(tmp_path / "out" / "short_rbfnn-intsmc.csv")
    data = np.load(tmp_path / "out" / "short_rbfnn-intsmc.npz")
    assert np.array_equal(back["t"], data["t"]) and len(back["t"]) == 501
    assert np.array_equal(back["psid"], data["state"][:, 11])
    assert np.array_equal(back["tau1"], data["control"][:, 1])


@pytest.mark.parametrize(("gains", "status"), [(None, "completed"), ("rule", "completed"), ("paper", "diverged")])
def test_run_and_sweep_fly_the_gains_that_gains_names(tmp_path, gains, status):
    """``--gains paper`` flies the paper's gains on the Crazyflie, which lose it at 0.076 s
    (docs/real-vehicles.md); ``--gains rule`` is the scenario's own default here."""
    args = [] if gains is None else ["--gains", gains]
    assert main(["run", "crazyflie-helix", "--controller", "pd-intsmc", "--out", str(tmp_path / "run"), *args]) == 0
    doc = json.loads((tmp_path / "run" / "crazyflie-helix_pd-intsmc.json").read_text())
    assert doc["status"] == status
    s = quadctl.scenario("crazyflie-helix").replace(duration=0.5)
    (tmp_path / "s.toml").write_text(quadctl.io.scenario_to_toml(s))
    out = tmp_path / "sweep"
    sweep = ["sweep", str(tmp_path / "s.toml"), "--n", "2", "--controller", "pd-intsmc", "--out", str(out)]
    assert main([*sweep, *args]) == 0
    settings = json.loads(next(out.rglob("manifest.json")).read_text())["settings"]
    flown = s if gains is None else s.replace(gains=gains)
    assert settings["scenario_sha256"] == quadctl.batch.scenario_hash(flown, "pd-intsmc")
    with pytest.raises(SystemExit):
        main(["run", "crazyflie-helix", "--gains", "tuned"])


def test_scenarios_lists_what_ships(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    names = [line.split()[0] for line in out.splitlines()]
    assert names == list(quadctl.scenarios())
    assert {"paper-4.1", "paper-4.2", "paper-4.3", "crazyflie-helix", "hummingbird-wind"} <= set(names)


def test_errors_are_messages_not_tracebacks(tmp_path, capsys):
    assert main(["run", "paper-9.9", "--out", str(tmp_path)]) == 2
    assert "quadctl: error:" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nduration = -1\n')
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    assert "bad.toml" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["run", "paper-4.1", "--controller", "lqr"])


def test_the_installed_command_runs():
    out = subprocess.run([sys.executable, "-m", "quadctl", "scenarios"], capture_output=True, text=True, check=True)
    assert "paper-4.2" in out.stdout
