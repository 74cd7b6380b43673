"""What flights show: their metrics (:mod:`~quadctl.analysis.metrics`, also
:mod:`quadctl.metrics`) and figures (:mod:`~quadctl.analysis.plot`, also :mod:`quadctl.plot`);
and what a path will ask of a vehicle before it flies
(:func:`~quadctl.analysis.feasibility.check_trajectory`)."""

from __future__ import annotations

from . import metrics, plot
from .feasibility import Feasibility, check_trajectory

__all__ = ["Feasibility", "check_trajectory", "metrics", "plot"]
