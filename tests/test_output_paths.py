"""Output paths the user chose: a name from a scenario file (someone else's, perhaps) never
decides where files go (quadctl.model.labels.file_stem, the CLI's run and sweep)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import quadctl
from quadctl.cli import main
from quadctl.io import scenario_to_toml
from quadctl.model.labels import MAX_STEM, file_stem

SAFE = re.compile(r"^[A-Za-z0-9+][A-Za-z0-9._+-]*$")
HOSTILE = ["../../escaped", "/etc/evil", "x\x00y", "é" * 300]
"""Names flown end to end (each flight draws its figures); the property test covers the rest."""


@given(st.text(max_size=400))
@settings(max_examples=500, deadline=None)
def test_a_stem_is_one_plain_file_name(name):
    stem = file_stem(name)
    assert SAFE.match(stem) and ".." not in stem and len(stem) <= MAX_STEM
    folder = Path("/tmp/quadctl-out")
    for suffix in (".npz", "_summary.png", ""):
        assert (folder / f"{stem}{suffix}").resolve().parent == folder.resolve()


@pytest.mark.parametrize(
    ("name", "stem"), [("paper-4.1", "paper-4.1"), ("../../escaped", "escaped"), ("a/b", "a_b"), ("..", "unnamed")]
)
def test_ordinary_names_keep_their_look(name, stem):
    assert file_stem(name) == stem


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


@pytest.mark.parametrize("name", HOSTILE, ids=[repr(n[:12]) for n in HOSTILE])
def test_quadctl_run_writes_inside_out_whatever_the_name(tmp_path, capsys, name):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    s = quadctl.scenario("paper-4.1").replace(name=name, duration=0.02, disturbances=quadctl.Disturbances())
    (work / "s.toml").write_text(scenario_to_toml(s))
    before = _files(tmp_path)
    out = work / "out"
    assert main(["run", str(work / "s.toml"), "--out", str(out), "--csv"]) == 0
    new = _files(tmp_path) - before
    assert new and all(out in p.parents for p in new), sorted(new)
    printed = [Path(line.strip()) for line in capsys.readouterr().out.splitlines() if line.startswith("  ")]
    assert set(printed) == new  # the CLI says what it wrote, every path


def test_quadctl_sweep_writes_inside_out_whatever_the_name(tmp_path, capsys):
    s = quadctl.scenario("paper-4.1").replace(name="../../escaped", duration=0.02, disturbances=quadctl.Disturbances())
    (tmp_path / "s.toml").write_text(scenario_to_toml(s))
    out = tmp_path / "deep" / "out"
    assert (
        main(["sweep", str(tmp_path / "s.toml"), "--n", "3", "--vary", "params.m=uniform:0.6:0.9", "--out", str(out)])
        == 0
    )
    new = _files(tmp_path) - {tmp_path / "s.toml"}
    assert new and all(out in p.parents for p in new), sorted(new)
    printed = [Path(line.strip()) for line in capsys.readouterr().out.splitlines() if line.startswith("  /")]
    assert printed and all(p.exists() and out in p.parents for p in printed)


def test_a_sweep_whose_every_run_is_refused_reports_instead_of_crashing(tmp_path, capsys):
    code = main(["sweep", "paper-4.1", "--n", "3", "--vary", "params.m=normal:-5:0.01", "--out", str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    assert "3 did not complete" in out and "(no completed flight)" in out and "QuadParams.m" in out
