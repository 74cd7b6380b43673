"""Pure-Python reference implementation of quadctl: the oracle the Rust core is tested against.

The same plant, RK4 integrator, controllers and closed loop as the Rust core, written in plain
Python and numpy from the paper, ``paper-notes.md`` and ``docs/algorithm.md`` (the contract both
implementations follow step by step). It shares no code with the core.

Modules: :mod:`.dynamics` (eqs. 1, 2, 6, 9, 10, 12, 26), :mod:`.integrator` (RK4),
:mod:`.noise` (splitmix64 + Box-Muller), :mod:`.trajectory` (section 10),
:mod:`.controllers` (sections 9 and 11), :mod:`.se3` (section 12), :mod:`.closed_loop` (sections 5-8).
"""

from .closed_loop import simulate
from .controllers import CONTROLLERS, make_controller
from .dynamics import (
    body_moment_to_tau,
    body_rate_matrix,
    coriolis_matrix,
    inverse_mixer,
    mass_matrix,
    mixer,
    rotation_matrix,
    state_derivative,
    tau_to_body_moment,
    thrust_direction,
    uncertainty,
)
from .integrator import rk4_period, rk4_step
from .noise import noise_block, normal
from .trajectory import sample as sample_trajectory

__all__ = [
    "simulate",
    "make_controller",
    "CONTROLLERS",
    "rotation_matrix",
    "thrust_direction",
    "body_rate_matrix",
    "body_moment_to_tau",
    "tau_to_body_moment",
    "mass_matrix",
    "coriolis_matrix",
    "uncertainty",
    "state_derivative",
    "mixer",
    "inverse_mixer",
    "rk4_step",
    "rk4_period",
    "normal",
    "noise_block",
    "sample_trajectory",
]
