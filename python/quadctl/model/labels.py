"""The names of things: state and control components, disturbance channels, setpoint
components, diagnostic flag bits and the controllers the core implements.

Every other module takes its labels from here, so that a column, a key or an error message
spells a component the same way everywhere.
"""

from __future__ import annotations

import re
import unicodedata

from .. import _core
from ..errors import ParameterError

__all__ = [
    "STATE_LABELS",
    "CONTROL_LABELS",
    "SETPOINT_LABELS",
    "CHANNELS",
    "COMPONENT_LABELS",
    "CONTROLLERS",
    "check_controller",
    "file_stem",
    "FLAG_PHI_CLAMP",
    "FLAG_THETA_CLAMP",
    "FLAG_THRUST_FLOOR",
    "FLAG_TILT_LIMIT",
    "FLAG_THRUST_LIMIT",
    "FLAG_ATTITUDE_SATURATED",
    "FLAG_YAW_SATURATED",
]

STATE_LABELS = ("x", "y", "z", "phi", "theta", "psi", "xd", "yd", "zd", "phid", "thetad", "psid")
"""The 12-state ``[xi, eta, xi_d, eta_d]``: position (m), ZYX Euler angles (rad) and their rates."""
CONTROL_LABELS = ("T", "tau1", "tau2", "tau3")
"""The control ``[T, tau]``: collective thrust (N) and the Euler-coordinate torque (N m)."""
SETPOINT_LABELS = ("x_r", "y_r", "z_r", "xd_r", "yd_r", "zd_r", "xdd_r", "ydd_r", "zdd_r", "psi_r", "psid_r", "psidd_r")
"""The components of a controller's setpoint, in order (the names the controller's errors use)."""
CHANNELS: tuple[str, ...] = tuple(_core.CHANNELS)
"""The six disturbance/noise channels (the core's ``disturbance::CHANNELS``): forces on x, y, z
(N), torques on phi, theta, psi (N m)."""

_EULER = ("phi", "theta", "psi")
COMPONENT_LABELS: dict[str, tuple[str, ...]] = {
    "state": STATE_LABELS,
    "reference": tuple(f"{s}_r" for s in STATE_LABELS),
    "control": CONTROL_LABELS,
    "f_hat": ("f_hat_x", "f_hat_y", "f_hat_z"),
    "eta_r_dd": tuple(f"{e}dd_r" for e in _EULER),
    "attitude_command": ("attitude_command_phi", "attitude_command_theta"),
    "noise": tuple(f"noise_{c}" for c in CHANNELS),
    "rotor_commands": tuple(f"rotor_command_{i}" for i in range(1, 5)),
    "rotor_speeds": tuple(f"rotor_speed_{i}" for i in range(1, 5)),
}
"""Column names of the components of the arrays that have them."""

CONTROLLERS: tuple[str, ...] = tuple(_core.controller_names())
"""The controllers quadctl implements (docs/controllers.md), in the core's order."""


def check_controller(controller: object) -> str:
    """``controller`` if it names one of :data:`CONTROLLERS`, else a :class:`ParameterError`."""
    if controller not in CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    return str(controller)


_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
_DOTS = re.compile(r"\.{2,}")
_SEPARATORS = re.compile(r"[._]*_[._]*")
MAX_STEM = 120
"""Most characters of a file-name stem made from a name (file systems allow 255 bytes)."""


def file_stem(name: object) -> str:
    """``name`` (a scenario's or a controller's) as a file-name stem that stays inside any folder
    it is joined to: letters, digits and ``. _ + -`` are kept (accents folded to ASCII), every run
    of anything else (``/``, ``\\``, NUL, spaces, ``:``) becomes ``_``; runs of dots and
    underscores fold, leading and trailing ones go (no hidden files, no ``..``, nothing read as
    an option), and the stem is at most :data:`MAX_STEM` characters, never empty. A name is data
    from a scenario file someone else may have written: it must not choose where files go."""
    text = unicodedata.normalize("NFKD", str(name)).encode("ascii", "ignore").decode()
    stem = _UNSAFE.sub("_", text)
    stem = _SEPARATORS.sub("_", _DOTS.sub(".", stem)).strip("._-")
    return stem[:MAX_STEM].rstrip("._-") or "unnamed"


# The bits are the core's (quadctl_core::controller::FLAGS); the reference sets the same ones.
FLAG_PHI_CLAMP: int = _core.FLAGS["PHI_CLAMP"]
"""Bit of ``diagnostics['flags']``: the arcsin argument of phi_r (eq. 25) was clamped to [-1, 1]."""
FLAG_THETA_CLAMP: int = _core.FLAGS["THETA_CLAMP"]
"""Bit of ``diagnostics['flags']``: the arcsin argument of theta_r (eq. 25) was clamped."""
FLAG_THRUST_FLOOR: int = _core.FLAGS["THRUST_FLOOR"]
"""Bit of ``diagnostics['flags']``: the commanded thrust was raised to its floor."""
FLAG_TILT_LIMIT: int = _core.FLAGS["TILT_LIMIT"]
"""Bit of ``diagnostics['flags']``: the thrust vector was held to the tilt cone (``Gains.tilt_max``)."""
FLAG_THRUST_LIMIT: int = _core.FLAGS["THRUST_LIMIT"]
"""Bit of ``diagnostics['flags']``: the thrust was clamped to what the rotors give."""
FLAG_ATTITUDE_SATURATED: int = _core.FLAGS["ATTITUDE_SATURATED"]
"""Bit of ``diagnostics['flags']``: the allocation scaled the roll and pitch moments down."""
FLAG_YAW_SATURATED: int = _core.FLAGS["YAW_SATURATED"]
"""Bit of ``diagnostics['flags']``: the allocation cut the yaw moment."""
