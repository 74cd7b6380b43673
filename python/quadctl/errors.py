"""The exceptions quadctl raises.

``ParameterError`` is a ``ValueError`` so that ``except ValueError`` catches a bad field, as
users expect; its message names the field and the allowed range. The Rust core reports its
own errors through the same classes (see ``quadctl._core``).
"""

from __future__ import annotations

__all__ = ["QuadctlError", "ParameterError", "ScenarioError", "InternalError"]


class QuadctlError(Exception):
    """Base class of quadctl's own exceptions."""


class ParameterError(QuadctlError, ValueError):
    """A parameter, gain, array or name outside what quadctl accepts."""


class ScenarioError(ParameterError):
    """A scenario file or definition that cannot be flown (names the file and the key)."""


class InternalError(QuadctlError, RuntimeError):
    """A bug inside the Rust core (a caught panic); please report it with the inputs that caused it."""
