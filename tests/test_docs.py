"""The documentation's examples run as written.

Every ```` ```python ```` block of README.md and docs/*.md is executed: the blocks of one file
in order, as one script, in a scratch folder (so that files a block writes do not land in the
repository), with matplotlib's non-interactive backend. The script keeps the blocks on their
lines of the Markdown file (everything else blank), so a traceback points at the doc's own
line. A block that cannot run here would have to be marked ```` ```python no-run ````; none is.
The full TOML example of docs/scenarios.md must load, too.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\S*)(.*)$")


def blocks(path: Path, language: str = "python") -> list[tuple[int, str, str]]:
    """``(first line, info string, code)`` of every fenced block in ``language`` (lines from 1)."""
    out, current, start, info = [], None, 0, ""
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        m = FENCE.match(line)
        if current is None and m and m.group(1) == language:
            current, start, info = [], number + 1, m.group(2).strip()
        elif current is not None and line.startswith("```"):
            out.append((start, info, "\n".join(current)))
            current = None
        elif current is not None:
            current.append(line)
    return out


def script(path: Path) -> str:
    """The runnable blocks of ``path`` at their own line numbers, the rest blank."""
    lines = [""] * (len(path.read_text().splitlines()) + 1)
    for start, info, code in blocks(path):
        if "no-run" in info.split():
            continue
        for i, line in enumerate(code.splitlines()):
            lines[start - 1 + i] = line
    return "\n".join(lines) + "\n"


WITH_PYTHON = [d for d in DOCS if blocks(d)]


def test_the_docs_have_python_blocks_and_none_is_left_out():
    names = {d.name for d in WITH_PYTHON}
    assert {"README.md", "batch.md", "metrics.md", "scenarios.md", "reliability.md"} <= names
    left_out = [(d.name, line) for d in DOCS for line, info, _ in blocks(d) if "no-run" in info.split()]
    assert left_out == []


@pytest.mark.parametrize("doc", WITH_PYTHON, ids=[d.name for d in WITH_PYTHON])
def test_the_python_blocks_run(doc, tmp_path):
    file = tmp_path / doc.with_suffix(".py").name
    file.write_text(script(doc))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED="0")
    out = subprocess.run(
        [sys.executable, str(file)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, f"{doc.name}:\n{out.stdout[-3000:]}\n{out.stderr[-5000:]}"


def test_the_full_scenario_example_loads():
    from quadctl.model.scenario_files import parse_scenario

    full = [code for _, _, code in blocks(ROOT / "docs" / "scenarios.md", "toml") if "[initial_state]" in code]
    assert len(full) == 1
    s = parse_scenario(full[0], "docs/scenarios.md")
    assert s.name == "my-flight" and s.params.m == 0.9 and s.noise.seed == 1
