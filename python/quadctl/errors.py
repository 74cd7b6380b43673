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
    """A parameter, gain, array or name outside what quadctl accepts.

    ``field`` is the dotted name the message starts with (``"Scenario.duration"``,
    ``"initial_state.phi"`` from the core), or ``None``; :attr:`reason` is the rest of the
    message. The scenario-file reader uses them to point at the key in the file.
    """

    def __init__(self, message: str = "", field: str | None = None) -> None:
        super().__init__(message)
        self.field = field

    @property
    def reason(self) -> str:
        """The message without the field it starts with (``"must be > 0, got -1.0"``)."""
        message = str(self)
        if self.field and message.startswith(self.field):
            return message[len(self.field) :].lstrip(" :")
        return message

    @property
    def after_field(self) -> str:
        """The message after the field it starts with, its separator kept: ``" must be > 0,
        got -1.0"`` after a range, ``": the estimator keeps ..."`` before a reason that is a
        sentence of its own (the core's two forms)."""
        message = str(self)
        if self.field and message.startswith(self.field):
            return message[len(self.field) :]
        return ": " + message

    def renamed(self, field: str) -> ParameterError:
        """The same error about ``field`` (``Scenario.duration`` for the core's ``duration``):
        the message with its field replaced and the rest word for word, so that every layer
        reports a reason as the core words it."""
        return ParameterError(field + self.after_field, field)


class ScenarioError(ParameterError):
    """A scenario file or definition that cannot be flown (names the file and the key)."""


class InternalError(QuadctlError, RuntimeError):
    """A bug inside the Rust core (a caught panic); please report it with the inputs that caused it."""
