"""Many flights: batches and Monte Carlo sweeps (:mod:`~quadctl.studies.batch`, also
:mod:`quadctl.batch`), the paper's section 4 (:mod:`~quadctl.studies.reproduce`) and every
controller on the real vehicles (:mod:`~quadctl.studies.real_vehicles`)."""

from __future__ import annotations

from . import batch, real_vehicles, reproduce

__all__ = ["batch", "real_vehicles", "reproduce"]
