"""The gain rule as a scenario's gains: what a scenario flies when it names no gains.

A :class:`~quadctl.Scenario`'s ``gains`` is either a :class:`~quadctl.Gains` (one set, flown by
every controller as it is: the paper's, ``Gains()``, or any other) or a :class:`GainRule`: the
gains that :meth:`quadctl.Vehicle.gains` derives for each controller from the scenario's
vehicle and control rate (the core's ``controller::gain_rule``, docs/controllers.md), with
optional field changes on top. ``GainRule()`` is the default: on a vehicle with rotors every
controller flies the rule's gains; on the paper's ideal vehicle the rule gives the paper's
gains, so the paper's flights are the same either way. ``Scenario.gains_for(controller)`` is
the one place that turns either into the :class:`~quadctl.Gains` a flight uses.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import ParameterError
from .controller_options import ControllerOptions
from .params import Gains

if TYPE_CHECKING:
    from .vehicles import Vehicle

__all__ = ["GainRule", "GAINS_PRESETS", "gains_preset"]

GAINS_PRESETS = ("paper", "rule")
"""The gain sets a scenario can ask for by name: ``"paper"`` (``Gains()``, the paper's values)
and ``"rule"`` (``GainRule()``, the gain rule's for the vehicle and rate)."""

_FIELDS = tuple(f.name for f in dataclasses.fields(Gains))


@dataclass(frozen=True)
class GainRule:
    """The gain rule's gains for the scenario's vehicle, controller and rate, with ``changes``
    (a mapping of :class:`~quadctl.Gains` fields to values, e.g. ``GainRule({"kv": 10.0})``)
    applied on top.

    The changes are checked as :class:`~quadctl.Gains` checks its fields (a field by its name,
    its range), and kept as ``(name, value)`` pairs in the order of the fields of ``Gains``, so
    that equal changes make equal rules whatever order they were written in.
    """

    changes: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        raw = self.changes
        if isinstance(raw, Mapping):
            items = list(raw.items())
        elif isinstance(raw, (tuple, list)) and all(isinstance(p, (tuple, list)) and len(p) == 2 for p in raw):
            items = [tuple(p) for p in raw]
        else:
            raise ParameterError(
                f"GainRule.changes must be a mapping of Gains fields to values, got {type(raw).__name__}",
                "GainRule.changes",
            )
        names = [name for name, _ in items]
        unknown = sorted(n for n in names if n not in _FIELDS)
        if unknown:
            raise ParameterError(
                f"Gains has no field {unknown[0]!r}; fields: {', '.join(sorted(_FIELDS))}", f"Gains.{unknown[0]}"
            )
        if len(set(names)) != len(names):
            raise ParameterError("GainRule.changes names a field twice", "GainRule.changes")
        # Gains checks every changed field (its type, its range) and normalises it (floats, a
        # tuple of centers); each field's check stands alone, so the paper's gains serve.
        checked = dataclasses.replace(Gains(), **dict(items))
        ordered = tuple((name, getattr(checked, name)) for name in _FIELDS if name in names)
        object.__setattr__(self, "changes", ordered)

    def __getattr__(self, name: str) -> Any:
        # Only for names the instance lacks: a field of Gains read from a rule.
        if name in _FIELDS:
            raise AttributeError(
                f"a GainRule has no {name!r}: its gains depend on the controller, "
                f"read them with scenario.gains_for(controller).{name}"
            )
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __repr__(self) -> str:
        return f"GainRule({self.as_dict()!r})" if self.changes else "GainRule()"

    def as_dict(self) -> dict[str, Any]:
        """The changes as a ``{field: value}`` dict."""
        return dict(self.changes)

    def changed(self, changes: Mapping[str, Any]) -> GainRule:
        """This rule with more ``changes``: a field changed again takes the new value."""
        return GainRule({**self.as_dict(), **dict(changes)})

    def gains(
        self, vehicle: Vehicle, controller: str, rate_hz: float, options: ControllerOptions | None = None
    ) -> Gains:
        """The :class:`~quadctl.Gains` that ``controller`` flies on ``vehicle`` at ``rate_hz``
        with ``options``: ``vehicle.gains(controller, rate_hz, output, attitude_loop)`` with the
        changes applied."""
        o = options or ControllerOptions()
        base = vehicle.gains(controller, rate_hz, o.output, o.attitude_loop)
        return dataclasses.replace(base, **self.as_dict()) if self.changes else base


def gains_preset(name: object) -> Gains | GainRule:
    """The gain set ``name`` of :data:`GAINS_PRESETS` (``"paper"``: ``Gains()``; ``"rule"``:
    ``GainRule()``)."""
    if name == "paper":
        return Gains()
    if name == "rule":
        return GainRule()
    raise ParameterError(
        f"Scenario.gains must be a Gains, a GainRule or one of {', '.join(map(repr, GAINS_PRESETS))}, got {name!r}",
        "Scenario.gains",
    )
