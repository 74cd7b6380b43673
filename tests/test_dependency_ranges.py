"""Ranges for the library, pins for the tests: what a user installs beside quadctl may need
another patch release of numpy, nalgebra or gymnasium, so only ``Cargo.lock`` and the ``test``
extra name exact versions."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
EXACT = re.compile(r"(^|[^<>!~])==|^\s*=")
"""An exact requirement: pip's ``==`` or cargo's ``=``."""


def _cargo_requirements() -> list[tuple[str, str]]:
    out = []
    for path in [ROOT / "Cargo.toml", *sorted((ROOT / "rust").glob("*/Cargo.toml"))]:
        doc = tomllib.loads(path.read_text())
        tables = [doc.get("workspace", {}).get("dependencies", {})]
        tables += [doc.get(k, {}) for k in ("dependencies", "dev-dependencies", "build-dependencies")]
        for table in tables:
            for name, spec in table.items():
                version = spec if isinstance(spec, str) else spec.get("version")
                if version is not None:
                    out.append((f"{path.relative_to(ROOT)}:{name}", version))
    return out


def _python_requirements() -> list[tuple[str, str]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    out = [("dependencies", r) for r in project["dependencies"]]
    out += [(f"extra {k}", r) for k, reqs in project["optional-dependencies"].items() if k != "test" for r in reqs]
    return out


def test_the_exact_pattern_tells_a_pin_from_a_range():
    assert EXACT.search("gymnasium==1.4.0") and EXACT.search("=0.35.0")
    assert not EXACT.search("gymnasium>=1.1,<2") and not EXACT.search("0.35") and not EXACT.search("x~=1.0")


@pytest.mark.parametrize(("where", "version"), _cargo_requirements())
def test_rust_dependencies_are_ranges(where, version):
    assert not EXACT.search(version), f"{where} pins {version!r}: give a range (Cargo.lock holds the exact version)"


@pytest.mark.parametrize(("where", "requirement"), _python_requirements())
def test_python_dependencies_are_ranges(where, requirement):
    assert not EXACT.search(requirement), f"{where}: {requirement!r} is a pin; pins belong in the test extra"


def test_the_test_extra_is_pinned():
    test = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"]
    assert test and all("==" in r for r in test)
