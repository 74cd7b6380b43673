"""Shared fixtures: flights that several test modules compare are flown once per test run."""

from __future__ import annotations

import functools

import pytest

import quadctl


@functools.cache
def flight(scenario: str, controller: str, backend: str = "rust") -> quadctl.SimResult:
    """A shipped scenario flown once per test run (results are read-only by convention)."""
    return quadctl.simulate(quadctl.scenario(scenario), controller=controller, backend=backend)


@pytest.fixture(scope="session")
def fly():
    return flight
