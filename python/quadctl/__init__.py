"""quadctl: quadrotor flight control with adaptive RBF neural networks and double-loop
integral sliding mode control, on a Rust core.

The paper: "Adaptive RBFNNs/integral sliding mode control for a quadrotor aircraft".
Start with::

    import quadctl
    result = quadctl.simulate(quadctl.scenario("paper-4.1"), controller="rbfnn-intsmc")
    print(result.metrics["pos_rms_total"])

``controller=`` also takes a controller of your own written in Python (docs/own-controller.md).
"""

from __future__ import annotations

from . import batch, dynamics, metrics, plot
from ._core import __version__
from .controller import Controller
from .errors import InternalError, ParameterError, QuadctlError, ScenarioError
from .gain_rule import GainRule
from .params import Gains, QuadParams
from .python_controllers import ControllerOutputError, ControllerProtocol
from .result import SimResult
from .scenario import Axis, Disturbances, Harmonic, Noise, Scenario, Sensors, Waypoints, Wind
from .scenario_files import builtin_scenario as scenario
from .scenario_files import builtin_scenarios as scenarios
from .scenario_files import load_scenario
from .simulate import BACKENDS, CONTROLLERS, simulate
from .trajectories import sample_reference, setpoint
from .vehicles import Actuators, Vehicle, vehicle, vehicles

__all__ = [
    "__version__",
    "Actuators",
    "Axis",
    "BACKENDS",
    "CONTROLLERS",
    "Controller",
    "ControllerOutputError",
    "ControllerProtocol",
    "Disturbances",
    "GainRule",
    "Gains",
    "Harmonic",
    "InternalError",
    "Noise",
    "ParameterError",
    "QuadParams",
    "QuadctlError",
    "Scenario",
    "ScenarioError",
    "Sensors",
    "SimResult",
    "Vehicle",
    "Waypoints",
    "Wind",
    "batch",
    "dynamics",
    "metrics",
    "plot",
    "load_scenario",
    "sample_reference",
    "scenario",
    "scenarios",
    "setpoint",
    "simulate",
    "vehicle",
    "vehicles",
]
