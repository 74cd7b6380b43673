"""The real-vehicle scenarios: what SE3 must show on them, and the table of docs/real-vehicles.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import quadctl
from quadctl.studies import real_vehicles

DOC = Path(__file__).resolve().parents[1] / "docs" / "real-vehicles.md"


@pytest.fixture(scope="module")
def flights():
    return real_vehicles.fly_all()


def _by_controller(results, name, gains="own"):
    return next(r for r in results if r.controller == name and real_vehicles.gains_label(r) == gains)


@pytest.mark.parametrize("scenario", real_vehicles.SCENARIOS)
def test_se3_completes_every_rotor_scenario_inside_the_limits(flights, scenario):
    r = _by_controller(flights[scenario], "se3")
    assert r.completed, r.message
    a = r.scenario.actuators
    assert np.all((r.rotor_speeds >= a.omega_min) & (r.rotor_speeds <= a.omega_max))


@pytest.mark.parametrize("scenario", ["crazyflie-helix", "hummingbird-helix"])
def test_se3_tracks_the_nominal_helices_within_3_cm(flights, scenario):
    r = _by_controller(flights[scenario], "se3")
    assert r.metrics["pos_rms_after_transient_total"] < 0.03


def test_every_controller_flies_every_rotor_scenario(flights):
    for name in real_vehicles.SCENARIOS:
        flown = [(r.controller, real_vehicles.gains_label(r)) for r in flights[name]]
        expected = [(c, g) for c in quadctl.CONTROLLERS for g in (("own",) if c == "se3" else ("paper", "rule"))]
        assert flown == expected
        for r in flights[name]:
            assert r.status in ("completed", "diverged") and len(r.t) > 0
            if real_vehicles.gains_label(r) == "rule":
                assert r.completed, (name, r.controller, r.message)


def test_committed_report_is_current(flights):
    text = real_vehicles.report_markdown(flights, figure_dir="real-vehicles/figures")
    assert text.strip() in DOC.read_text(), (
        "docs/real-vehicles.md is stale: run "
        "`quadctl real-vehicles --out docs/real-vehicles --update-doc docs/real-vehicles.md`"
    )
