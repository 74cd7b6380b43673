"""What flights show: their metrics (:mod:`~quadctl.analysis.metrics`, also
:mod:`quadctl.metrics`) and their figures (:mod:`~quadctl.analysis.plot`, also
:mod:`quadctl.plot`)."""

from __future__ import annotations

from . import metrics, plot

__all__ = ["metrics", "plot"]
