"""Shared fixtures: flights that several test modules compare are flown once per test run."""

from __future__ import annotations

import functools
import json
import shutil
import subprocess
from pathlib import Path

import pytest

import quadctl


@functools.cache
def flight(scenario: str, controller: str, backend: str = "rust") -> quadctl.SimResult:
    """A shipped scenario flown once per test run (results are read-only by convention)."""
    return quadctl.simulate(quadctl.scenario(scenario), controller=controller, backend=backend)


@pytest.fixture(scope="session")
def fly():
    return flight


ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def firmware_library_dir() -> Path:
    """The folder of the C ABI's firmware build (``cargo build -p quadctl-ffi
    --no-default-features --profile firmware``, a no-op when CI has built it already), built
    once per test run; skips the test without cargo."""
    if shutil.which("cargo") is None:
        pytest.skip("needs cargo")
    subprocess.run(
        ["cargo", "build", "--quiet", "-p", "quadctl-ffi", "--no-default-features", "--profile", "firmware"],
        cwd=ROOT,
        check=True,
    )
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=ROOT, check=True, capture_output=True
    )
    return Path(json.loads(meta.stdout)["target_directory"]) / "firmware"
