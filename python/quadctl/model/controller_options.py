"""What a scenario's controller hands the vehicle and how fast its loops run: the output mode,
the position law's own rate and the vehicle's onboard attitude loop (docs/controllers.md,
"Outputs and loop rates"). The same three options as :class:`quadctl.Controller`, flown by
every backend, batch, sweep and scenario file."""

from __future__ import annotations

from dataclasses import dataclass

from .. import _core
from ..errors import ParameterError
from .params import check_real

__all__ = ["ControllerOptions", "check_option_types"]


def check_option_types(prefix: str, output: object, attitude_loop: object) -> None:
    """``output`` a string and ``attitude_loop`` a string or ``None``, the errors naming
    ``<prefix>output`` and ``<prefix>attitude_loop`` (the names themselves are the core's to
    check)."""
    if not isinstance(output, str):
        raise ParameterError(f"{prefix}output must be a string, got {type(output).__name__}", f"{prefix}output")
    if attitude_loop is not None and not isinstance(attitude_loop, str):
        raise ParameterError(
            f"{prefix}attitude_loop must be a string or None, got {type(attitude_loop).__name__}",
            f"{prefix}attitude_loop",
        )


@dataclass(frozen=True)
class ControllerOptions:
    """``ControllerOptions(output="thrust-torques", outer_rate_hz=None, attitude_loop=None)``.

    ``output`` is what the scenario's controller hands the vehicle: ``"thrust-torques"`` (the
    paper's ``[T, tau]``), ``"thrust-attitude"`` or ``"thrust-rates"`` (the position law alone,
    or with the attitude law's outer loop, for a vehicle whose attitude loop is its own; the
    single-loop ``bs-nlhinf`` and ``intbs-nlhinf`` offer no rates). A plant takes thrust and
    torques, so an attitude or rate output is flown through ``attitude_loop="se3"``, the SE3
    attitude loop on board at the scenario's ``rate_hz``. ``outer_rate_hz`` runs the position
    law at that rate (it must divide the scenario's ``rate_hz``; ``None``: ``rate_hz``).

    ``Scenario(controller_options=None)`` and ``ControllerOptions()`` fly alike: the paper's
    loop, one rate, ``[T, tau]``. The ranges are the core's (the scenario checks the options
    against its ``rate_hz``; whether the controller offers ``output`` when it flies: a batch
    row ``"invalid"``).
    """

    output: str = "thrust-torques"
    outer_rate_hz: float | None = None
    attitude_loop: str | None = None

    def __post_init__(self) -> None:
        check_option_types("ControllerOptions.", self.output, self.attitude_loop)
        if self.outer_rate_hz is not None:
            rate = check_real("ControllerOptions", "outer_rate_hz", self.outer_rate_hz)
            object.__setattr__(self, "outer_rate_hz", rate)
        try:
            _core.validate_controller_options(self.output, self.outer_rate_hz, self.attitude_loop)
        except ParameterError as exc:
            if exc.field is None:
                raise
            raise exc.renamed("ControllerOptions." + exc.field.rsplit(".", 1)[-1]) from None

    def flies_default(self, rate_hz: float) -> bool:
        """Whether these options fly the paper's loop at the control rate ``rate_hz``:
        ``[T, tau]``, no onboard loop, the position law at ``rate_hz`` (``outer_rate_hz`` None
        or equal to it). Such options are not passed to the core, so a scenario carrying them
        flies, and hashes, as one without."""
        return (
            self.output == "thrust-torques"
            and self.attitude_loop is None
            and (self.outer_rate_hz is None or self.outer_rate_hz == rate_hz)
        )

    def as_dict(self) -> dict[str, object]:
        """The options as the core and scenario files read them."""
        return {"output": self.output, "outer_rate_hz": self.outer_rate_hz, "attitude_loop": self.attitude_loop}
