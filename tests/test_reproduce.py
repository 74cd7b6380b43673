"""``quadctl reproduce`` writes every file it promises, and the committed report is current."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadctl.cli import main
from quadctl.studies import reproduce as rep

DOC = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def flights():
    return rep.fly_examples(), rep.fly_sign_like()


def test_reproduce_writes_every_file(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--quiet"]) == 0
    printed = capsys.readouterr().out
    figures = {p.name for p in (tmp_path / "figures").glob("*.png")}
    expected = {f"{ex.scenario}_{name}.png" for ex in rep.EXAMPLES for name in ex.paper_figures}
    assert figures == expected and len(figures) == 16
    for p in (tmp_path / "figures").glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    data = {p.name for p in (tmp_path / "data").iterdir()}
    flown = [(ex.scenario, c) for ex in rep.EXAMPLES for c in ex.controllers]
    assert data == {f"{s}_{c}.{ext}" for s, c in flown for ext in ("npz", "json")}
    report = (tmp_path / "report.md").read_text()
    assert "| 4.1: PD/IntSMC leaves the trajectory" in report and "| NO |" not in report
    assert report.strip() in printed


def test_every_claim_holds(flights):
    examples, sign_like = flights
    results = rep.claims(examples, sign_like)
    assert len(results) == 8
    assert [claim for claim, _, holds in results if not holds] == []


def test_committed_report_is_current(flights):
    """docs/reproduction.md holds the generated report; regenerate it to check its figures."""
    examples, sign_like = flights
    text = rep.report_markdown(examples, sign_like, figure_dir="reproduction/figures")
    assert text.strip() in DOC.read_text(), (
        "docs/reproduction.md is stale: run `quadctl reproduce --out docs/reproduction` and update it"
    )
