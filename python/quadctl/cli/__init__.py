"""The ``quadctl`` command line (:func:`main`): ``run``, ``scenarios``, ``reproduce``,
``real-vehicles`` and ``sweep``."""

from __future__ import annotations

from .main import EXIT_INTERRUPTED, build_parser, main

__all__ = ["EXIT_INTERRUPTED", "build_parser", "main"]
