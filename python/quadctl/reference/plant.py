"""What a real vehicle adds around the rigid body of :mod:`.dynamics`: rotors and motors, air
(drag and wind with gusts), sensors (noise and delay) and an unknown payload.

docs/algorithm.md sections 3 (plant), 4 (rotors) and 7 (wind and sensor noise); the Rust core's
``plant`` module is the other implementation. With no actuators and no drag the plant is the
paper's: :func:`.closed_loop.held_plant` integrates it and nothing here runs.

The integrated state of a rotor plant is the 12-state followed by the four rotor speeds (rad/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model.params import QuadParams
from ..model.scenario import Scenario, Sensors, Wind
from ..model.vehicles import Actuators
from .dynamics import body_moment_to_tau, state_derivative, tau_to_body_moment
from .noise import normal

__all__ = [
    "rotor_wrench",
    "rotor_squared_speeds",
    "rotor_commands",
    "signed_speeds",
    "first_gust",
    "next_gust",
    "measure",
    "RotorPlant",
]


def rotor_arms(layout: str, d: float) -> list[tuple[float, float, float]]:
    """``(x, y, spin)`` of rotors 1-4: ``+`` at 90, 180, 270, 0 degrees, ``x`` at 45, 135, 225,
    315 degrees, both at distance ``d``; rotors 1 and 3 have the positive yaw torque."""
    start, step = (math.pi / 2, math.pi / 2) if layout == "+" else (math.pi / 4, math.pi / 2)
    out = []
    for i in range(4):
        angle = start + i * step
        out.append((d * math.cos(angle), d * math.sin(angle), 1.0 if i % 2 == 0 else -1.0))
    return out


def _allocation(layout: str, p: QuadParams) -> np.ndarray:
    """The 4x4 matrix ``B`` with ``[T, M_x, M_y, M_z] = B [O1^2 .. O4^2]``: each rotor's thrust
    ``b O^2`` along body z at ``(x, y)`` gives ``M_x = y F``, ``M_y = -x F``; its drag torque is
    ``spin kappa O^2``."""
    rows = [[p.b] * 4, [], [], []]
    for x, y, spin in rotor_arms(layout, p.d):
        rows[1].append(y * p.b)
        rows[2].append(-x * p.b)
        rows[3].append(spin * p.kappa)
    return np.array(rows)


def rotor_wrench(layout: str, omega_sq: Sequence[float], p: QuadParams) -> list[float]:
    """Squared rotor speeds to ``[T, M_x, M_y, M_z]`` (eq. 1 for the layout)."""
    return (_allocation(layout, p) @ np.asarray(omega_sq, dtype=float)).tolist()


def rotor_squared_speeds(layout: str, control: Sequence[float], eta: Sequence[float], p: QuadParams) -> list[float]:
    """The squared rotor speeds ``[T, tau]`` needs at attitude ``eta``: ``M_b = W^-T tau``, then
    the allocation inverted. Negative entries: no rotor speeds make it."""
    m_b = tau_to_body_moment(eta, control[1:4])
    wrench = np.array([float(control[0]), *m_b.tolist()])
    return np.linalg.solve(_allocation(layout, p), wrench).tolist()


def signed_speeds(omega_sq: Sequence[float]) -> list[float]:
    """``sign(w) sqrt(|w|)`` of each squared speed."""
    return [math.copysign(math.sqrt(abs(w)), w) for w in omega_sq]


def rotor_commands(act: Actuators, control: Sequence[float], eta: Sequence[float], p: QuadParams) -> list[float]:
    """The mixer of a flight computer: the squared speeds ``control`` needs at ``eta``, each
    clipped to ``[omega_min^2, omega_max^2]``, then the square root (rad/s)."""
    lo, hi = act.omega_min**2, act.omega_max**2
    return [math.sqrt(min(max(w, lo), hi)) for w in rotor_squared_speeds(act.layout, control, eta, p)]


def first_gust(wind: Wind) -> list[float]:
    """``g_0 = gust_sd n(seed, 0, c)`` per axis."""
    return [wind.gust_sd[c] * normal(wind.seed, 0, c) for c in range(3)]


def next_gust(wind: Wind, previous: Sequence[float], k: int, h: float) -> list[float]:
    """``g_k = a g_(k-1) + gust_sd sqrt(1 - a^2) n(seed, k, c)``, ``a = exp(-h / gust_time)``."""
    a = math.exp(-h / wind.gust_time)
    b = math.sqrt(1.0 - a * a)
    return [a * previous[c] + wind.gust_sd[c] * b * normal(wind.seed, k, c) for c in range(3)]


def measure(sensors: Sensors, k: int, now: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """What the controller sees at period ``k``: the state now (or one period ago with
    ``delay``) plus ``noise_sd[c] n(seed, 2k + c // 6, c % 6)`` on component ``c``."""
    out = (previous if sensors.delay else now).copy()
    if sensors.noise_sd is not None:
        for c, sd in enumerate(sensors.noise_sd):
            if sd != 0.0:
                out[c] += sd * normal(sensors.seed, 2 * k + c // 6, c % 6)
    return out


class RotorPlant:
    """The rigid body of ``scenario.params`` plus its payload, flown through its actuators (or
    through the controller's ``[T, tau]`` directly when it has none) with drag and wind."""

    def __init__(self, scenario: Scenario) -> None:
        self.params = QuadParams(**{**scenario.params.as_dict(), "m": scenario.params.m + scenario.payload})
        self.actuators = scenario.actuators
        self.drag = scenario.drag
        self.uncertainty = scenario.uncertainty

    def rhs(
        self,
        control: np.ndarray,
        commands: Sequence[float],
        force: Sequence[float],
        torque: Sequence[float],
        wind_velocity: Sequence[float],
    ):
        """``f(t, z)`` over one period for the 16-state ``z = [s, omega]``, with the control,
        the rotor commands, the disturbance force and torque and the wind held."""
        p, act, drag = self.params, self.actuators, self.drag

        def f(t: float, z: np.ndarray) -> np.ndarray:
            s, omega = z[:12], z[12:]
            if act is None:
                thrust, tau = float(control[0]), control[1:4].tolist()
            else:
                wrench = rotor_wrench(act.layout, (omega * omega).tolist(), p)
                thrust, tau = wrench[0], body_moment_to_tau(s[3:6], wrench[1:4]).tolist()
            # Eq. (12) subtracts D_xi; drag is a force on the vehicle, so it enters negated.
            f_drag = [-drag[i] * (s[6 + i] - wind_velocity[i]) for i in range(3)]
            held_force = [force[i] - f_drag[i] for i in range(3)]
            ds = state_derivative(t, s, thrust, tau, p, held_force, torque, self.uncertainty)
            if act is None or act.motor_tau == 0.0:
                domega = np.zeros(4)
            else:
                domega = (np.asarray(commands) - omega) / act.motor_tau
            return np.concatenate([ds, domega])

        return f
