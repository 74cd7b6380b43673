"""Type stub of the compiled extension ``quadctl._core`` (rust/quadctl-py).

Configuration dictionaries are the ones built by ``quadctl.model.config``; every function raises
``quadctl.errors.ParameterError`` for a missing, mistyped or out-of-range value and
``quadctl.errors.InternalError`` if the core fails internally.
"""

from collections.abc import Sequence
from typing import Any, Literal, NotRequired, TypedDict

import numpy as np
import numpy.typing as npt

__version__: str

# The core's rules, read by the Python package instead of repeating them.
ENVELOPE: tuple[float, ...]
"""Bounds on ``|x|`` of the 12 states (``closed_loop::ENVELOPE``, docs/algorithm.md section 8)."""
MAX_STEPS: int
"""Most control periods one flight may have."""
MAX_SUBSTEPS: int
"""Most RK4 steps per control period."""
MAX_SEGMENTS: int
MAX_PIECES: int
"""Most segments of a waypoint trajectory."""
MAX_WORKERS: int
"""Most threads a batch or a vector environment may run on."""
BYTES_PER_SAMPLE: int
"""Bytes one recorded sample takes (``TrajectoryRecorder::BYTES_PER_SAMPLE``)."""
FLAGS: dict[str, int]
"""The bits of ``diagnostics['flags']`` by name (``PHI_CLAMP``, ...; ``quadctl.model.labels.FLAG_*``)."""
LAYOUTS: tuple[str, ...]
"""Rotor layouts (``"+"``, ``"x"``)."""
NETWORK_INPUTS: tuple[str, ...]
"""Values of ``Gains.network_inputs``."""
CHANNELS: tuple[str, ...]
"""The six disturbance/noise channels, ``("x", "y", "z", "phi", "theta", "psi")``."""
ACTION_MODES: tuple[str, ...]
OBSERVATION_MODES: tuple[str, ...]
"""What a gym action commands (``episode::ActionMode::NAMES``): ``"wrench"``, ``"rotors"``, ``"attitude"``."""
VEHICLES: tuple[str, ...]
"""The names of the vehicle presets (``vehicle::NAMES``)."""

_Vec = Sequence[float] | npt.NDArray[np.float64]
_Config = dict[str, Any]
_ControllerName = Literal["rbfnn-intsmc", "pd-intsmc", "bs-nlhinf", "intbs-nlhinf", "se3"]
"""The names ``controller_names()`` returns (``quadctl.CONTROLLERS``; docs/controllers.md). Arguments
are typed ``str``: any other name raises ``ParameterError`` listing these."""

def mass_matrix(eta: _Vec, params: _Config) -> npt.NDArray[np.float64]: ...
def coriolis_matrix(eta: _Vec, eta_dot: _Vec, params: _Config) -> npt.NDArray[np.float64]: ...
def state_derivative(
    t: float,
    state: _Vec,
    thrust: float,
    tau: _Vec,
    params: _Config,
    force: _Vec,
    torque: _Vec,
    uncertainty: bool = False,
) -> npt.NDArray[np.float64]: ...
def mix(omega_sq: _Vec, params: _Config) -> npt.NDArray[np.float64]: ...
def unmix(control: _Vec, params: _Config) -> npt.NDArray[np.float64]: ...
def noise_block(seed: int, periods: int) -> npt.NDArray[np.float64]: ...
def derive_seed(base: int, index: int) -> int: ...
def controller_names() -> list[_ControllerName]: ...
def validate_flight(flight: _Config) -> None:
    """Check a flight as the core checks every flight; a ``ParameterError`` whose ``field``
    names the value (``"initial_state.phi"``, ``"actuators.motor_tau"``, ...)."""

def validate_job(flight: _Config, gains: _Config, controller: str) -> None:
    """Check a flight as ``simulate`` does before it flies (its controller options, the gains
    against the vehicle and the rates, the controller's outputs), flying nothing."""

def validate_controller_options(
    output: str,
    outer_rate_hz: float | None = None,
    attitude_loop: str | None = None,
) -> None:
    """Check controller options by the rules that depend neither on the controller nor on the
    control rate (the output and loop names, ``outer_rate_hz`` > 0, an attitude or rate output
    flown through an onboard loop); a ``ParameterError`` whose ``field`` is
    ``"controller_options.<name>"``."""

def validate_params(params: _Config) -> None:
    """The ranges of ``QuadParams`` (error ``field``: ``"params.<name>"``)."""

def validate_gains(gains: _Config) -> None:
    """The ranges of ``Gains`` (error ``field``: ``"gains.<name>"``)."""

def validate_actuators(actuators: _Config) -> None:
    """The ranges of ``Actuators`` (error ``field``: ``"actuators.<name>"``)."""

def validate_axis(axis: _Vec) -> None:
    """The ranges of one harmonic ``Axis`` ``[offset, rate, a, b]`` (error ``field``: ``"axis.<name>"``)."""

def validate_trajectory(trajectory: _Config) -> None:
    """The rules of a ``Harmonic`` or ``Waypoints`` trajectory (error ``field``: ``"trajectory.x.a"``,
    ``"trajectory.points"``, ``"trajectory.durations[1]"``, ...)."""

def validate_disturbances(disturbances: _Config) -> None:
    """The ranges of the steps ``magnitude``, ``onset`` (error ``field``: ``"disturbances.onset[x]"``, ...)."""

def validate_noise(noise: _Config) -> None:
    """The ranges of the force/torque noise ``sd``, ``seed`` (error ``field``: ``"noise.sd[x]"``, ...)."""

def validate_wind(wind: _Config) -> None:
    """The ranges of ``Wind`` (error ``field``: ``"wind.<name>"``)."""

def validate_sensors(sensors: _Config) -> None:
    """The ranges of ``Sensors`` (error ``field``: ``"sensors.noise_sd[<index>]"``)."""

def validate_imu(imu: _Config) -> None:
    """The ranges of ``Imu`` (error ``field``: ``"sensors.imu.<name>[<axis>]"``)."""

def validate_position_sensor(position: _Config) -> None:
    """The ranges of ``PositionSensor`` that do not depend on the control rate (error
    ``field``: ``"sensors.position_sensor.<name>"``)."""

def sensor_presets() -> dict[str, Any]:
    """The core's sensor presets (``{"imu": {...}, "position": {...}}``) and capacities."""

def sample_sensor_suite(suite: _Config, rate_hz: float, g: float, states: np.ndarray) -> dict[str, np.ndarray]:
    """The core's sensor suite stepped over ``states`` (``(n, 12)``): ``gyro``, ``accel``,
    ``position``, ``velocity``, ``attitude`` (``(n, 3)``), ``age`` (``(n,)``), ``imu_bias``
    (``(n, 6)``); ``NaN`` where nothing was given."""

def replay_estimator(flight: _Config, states: np.ndarray) -> dict[str, Any]:
    """The flight's onboard estimator over its true ``states`` (one row a control period), as the
    closed loop steps it: ``state`` (``(n, 12)``), ``sd`` (``(n, 15)``), ``nees``, ``nis``,
    ``accepted`` (``(n,)``) and ``config`` (the settings as matched to the sensors)."""

def validate_rate(rate_hz: float) -> float:
    """``rate_hz`` if it is a valid control rate (``controller::check_rate``; error ``field``: ``"rate_hz"``)."""

def vehicle_preset(name: str) -> dict[str, Any]:
    """The preset called ``name`` as ``vehicle_presets`` gives it; else a ``ParameterError`` (``field``:
    ``"vehicle"``) listing the presets."""

def default_reward_weights() -> dict[str, float]:
    """The default reward weights of ``Episodes`` by name (``RewardWeights::default``)."""

def simulate(
    flight: _Config, gains: _Config, controller: str, record_every: int | None = 1, metrics: _Config | None = None
) -> dict[str, Any]: ...
def _debug_panic() -> None: ...

class Controller:
    def __init__(
        self,
        name: str,
        params: _Config,
        gains: _Config,
        rate_hz: float,
        actuators: _Config | None = None,
        output: Literal["thrust-torques", "thrust-attitude", "thrust-rates"] = "thrust-torques",
        outer_rate_hz: float | None = None,
        attitude_loop: Literal["se3"] | None = None,
    ) -> None: ...
    def update(
        self,
        t: float,
        state: _Vec,
        setpoint: _Vec | None = None,
        *,
        reference: _Vec | None = None,
        out: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]: ...
    def reset(self) -> None: ...
    def diagnostics(self) -> dict[str, Any]: ...
    @property
    def name(self) -> _ControllerName: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def output(self) -> Literal["thrust-torques", "thrust-attitude", "thrust-rates"]: ...
    @property
    def outer_rate_hz(self) -> float: ...
    @property
    def attitude_loop(self) -> Literal["se3"] | None: ...
    def setpoint(self) -> npt.NDArray[np.float64] | None: ...

def math_kernel(name: str, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
def sample_trajectory(trajectory: _Config, t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
def simulate_batch(
    jobs: list[tuple[_Config, _Config, str]],
    record_every: int | None = None,
    workers: int = 1,
    metrics: _Config | None = None,
) -> list[dict[str, Any]]: ...
def simulate_python(
    flight: _Config, controller: object, record_every: int | None = 1, metrics: _Config | None = None
) -> dict[str, Any]: ...
def spare_recording_bytes() -> int: ...
def default_params() -> dict[str, float]: ...
def default_gains() -> dict[str, Any]: ...

class _GainField(TypedDict):
    """One row of the core's gain table (``quadctl_core::controller::GAIN_FIELDS``)."""

    name: str
    """The field of ``Gains`` and key of a gains dict (``"kv"``)."""
    field: str
    """The name errors give it (``"gains.kv"``)."""
    unit: str
    """Its unit (``"-"``: none; ``"as X"``: the units of the network's inputs)."""
    doc: str
    kind: Literal["number", "numbers", "choice"]
    default: float | list[float] | str
    length: int | None
    """How many values a ``"numbers"`` gain has (its default's count)."""
    lengths: NotRequired[list[int]]
    """The counts it may have, where more than one (``centers``: the network's sizes)."""
    range: Literal["positive", "non_negative", "finite", "within", "one_of"]
    allowed: str
    """The range in the words of the core's error (``"finite and > 0"``)."""
    lo: float | None
    hi: float | None
    hi_open: bool | None
    """For ``"within"``: ``lo <= v < hi`` if true, ``lo <= v <= hi`` if false."""
    choices: list[str] | None
    """For ``"one_of"``: the names allowed."""

def gain_fields() -> list[_GainField]:
    """Every gain in the order of the fields of ``Gains``: name, unit, default, range, meaning."""

def vehicle_presets() -> list[dict[str, Any]]: ...
def vehicle_gains(
    name: str,
    params: _Config,
    actuators: _Config | None,
    rate_hz: float,
    output: str = "thrust-torques",
    attitude_loop: str | None = None,
) -> dict[str, Any]: ...

class Episodes:
    def __init__(
        self,
        flight: _Config,
        gains: _Config,
        num_envs: int,
        action: str,
        decimation: int,
        max_steps: int,
        limits: _Config,
        reward: _Config,
        observe: str = "state",
        workers: int = 1,
    ) -> None: ...
    def reset(
        self, indices: npt.NDArray[np.int64], states: npt.NDArray[np.float64], seeds: npt.NDArray[np.uint64]
    ) -> None: ...
    def observe(self) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.NDArray[np.floating], skip: npt.NDArray[np.bool_] | None = None
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]: ...
    def states(self) -> npt.NDArray[np.float64]: ...
    def rotor_speeds(self) -> npt.NDArray[np.float64]: ...
    def times(self) -> npt.NDArray[np.float64]: ...
    def estimates(self) -> npt.NDArray[np.float64]: ...
    def position_errors(self) -> npt.NDArray[np.float64]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def hover_action(self) -> list[float]: ...
    @property
    def observation_bounds(self) -> list[float]: ...
    @property
    def max_moments(self) -> list[float]: ...
    @property
    def step_period(self) -> float: ...
    @property
    def observation_lows(self) -> list[float]: ...
    @property
    def observe_mode(self) -> str: ...

class Estimator:
    def __new__(
        cls,
        gravity: float,
        rate_hz: float,
        *,
        gyro_noise: float | None = None,
        accel_noise: float | None = None,
        gyro_bias_walk: float | None = None,
        accel_bias_walk: float | None = None,
        position_sd: float | None = None,
        velocity_sd: float | None = None,
        attitude_sd: float | None = None,
        yaw_sd: float | None = None,
        initial_position_sd: float | None = None,
        initial_velocity_sd: float | None = None,
        initial_attitude_sd: float | None = None,
        gyro_bias_sd: float | None = None,
        accel_bias_sd: float | None = None,
        gate_sigma: float | None = None,
        gate_probability: float | None = None,
    ) -> Estimator: ...
    def predict(self, gyro: _Vec, accel: _Vec) -> None: ...
    def correct(
        self,
        position: _Vec,
        attitude: _Vec | None = None,
        yaw: float | None = None,
        age: float = 0.0,
        velocity: _Vec | None = None,
    ) -> bool: ...
    def reset(self, state: _Vec | None = None) -> None: ...
    @property
    def state(self) -> npt.NDArray[np.float64]: ...
    @property
    def covariance(self) -> npt.NDArray[np.float64]: ...
    @property
    def nis(self) -> float: ...
    @property
    def gyro_bias(self) -> npt.NDArray[np.float64]: ...
    @property
    def accel_bias(self) -> npt.NDArray[np.float64]: ...
    @property
    def quaternion(self) -> npt.NDArray[np.float64]: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def max_age(self) -> float: ...
