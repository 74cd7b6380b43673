"""The environments of :mod:`quadctl.gym`: configuration, the single environment and the vector
environment, all over ``quadctl._core.Episodes`` (``rust/quadctl-core/src/episode.rs``).

Everything about the physics, the actions, the observation and the reward happens in Rust; this
module draws the initial states from the environment's ``np_random`` and follows the gymnasium
conventions (spaces, seeding, autoreset). docs/gym.md describes the environments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import _core
from ..errors import ParameterError
from ..flights.workers import resolve_workers
from ..model.config import flight_config, scenario_gains_config
from ..model.gain_rule import GainRule
from ..model.params import Gains, check_real
from ..model.scenario import Axis, Harmonic, Scenario
from ..model.scenario_files import resolve_scenario
from ..model.vehicles import Vehicle
from ..model.vehicles import vehicle as preset
from .render import RENDER_MODES, EnvRenderer

__all__ = [
    "TASKS",
    "ACTIONS",
    "OBSERVATIONS",
    "OBSERVATION_LABELS",
    "SENSOR_OBSERVATION_LABELS",
    "REWARD_WEIGHTS",
    "EnvConfig",
    "make_config",
    "QuadEnv",
    "QuadVecEnv",
    "HoverEnv",
    "TrackEnv",
    "HoverVecEnv",
    "TrackVecEnv",
]

TASKS = ("hover", "track")
"""``hover``: hold a point; ``track``: follow the reference trajectory of a scenario."""
ACTIONS: tuple[str, ...] = _core.ACTION_MODES
"""What an action in ``[-1, 1]^4`` commands (docs/gym.md; the core's ``ActionMode::NAMES``):
collective thrust and body moments, rotor speeds, or thrust and the attitude set point of the
paper's IntSMC inner loop."""
OBSERVATION_LABELS = (
    "e_x",
    "e_y",
    "e_z",
    "e_phi",
    "e_theta",
    "e_psi",
    "e_xd",
    "e_yd",
    "e_zd",
    "e_phid",
    "e_thetad",
    "e_psid",
    "xdd_r",
    "ydd_r",
    "zdd_r",
    "a0",
    "a1",
    "a2",
    "a3",
)
"""The 19 observation components: the tracking error ``reference - state`` in the state's
layout (reference attitude ``(0, 0, psi_r)``, yaw error wrapped into ``[-pi, pi)``), the
reference acceleration, and the last action."""
OBSERVATIONS: tuple[str, ...] = _core.OBSERVATION_MODES
"""What the policy observes (docs/gym.md, "Observation"; the core's ``ObservationMode::NAMES``):
``"state"``, the tracking error of the state the scenario's sensors give (the default);
``"estimate"``, the same of the onboard estimator's estimate; ``"sensors"``, the raw readings of
the onboard IMU and position sensor."""
SENSOR_OBSERVATION_LABELS = (
    "gyro_x",
    "gyro_y",
    "gyro_z",
    "accel_x",
    "accel_y",
    "accel_z",
    "fix_x",
    "fix_y",
    "fix_z",
    "fix_xd",
    "fix_yd",
    "fix_zd",
    "fix_phi",
    "fix_theta",
    "fix_psi",
    "fix_age",
    "new_fix",
    "x_r",
    "y_r",
    "z_r",
    "xd_r",
    "yd_r",
    "zd_r",
    "xdd_r",
    "ydd_r",
    "zdd_r",
    "psi_r",
    "psid_r",
    "a0",
    "a1",
    "a2",
    "a3",
)
"""The 32 components of the ``observe="sensors"`` observation: the IMU sample of the control
period just ended, the latest position fix with its age now and whether it arrived in the last
policy step, the reference now, and the last action (docs/gym.md)."""
REWARD_WEIGHTS: dict[str, float] = _core.default_reward_weights()
"""The default reward weights (docs/gym.md; the core's ``RewardWeights::default``): ``alive -
position |e_xi| - velocity |e_xi_d| - attitude |e_eta| - rate |e_eta_d| - action |a -
a_hover|^2`` per step, ``crash`` on the step that terminates the episode."""

_HOVER_SPREAD = (0.5, 0.5, 0.5, 0.3, 0.3, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5)
_TRACK_SPREAD = (0.1,) * 12


@dataclass(frozen=True)
class EnvConfig:
    """A checked environment configuration (build it with :func:`make_config`).

    ``scenario`` is what is flown (vehicle, plant, disturbances, sensors, the reference
    trajectory, the control rate ``rate_hz``; its ``duration`` is one episode), ``initial_state``
    and ``initial_spread`` the centre and half-widths of the uniform draw of the initial state.
    """

    task: str
    scenario: Scenario
    action: str
    policy_rate_hz: float
    decimation: int
    max_steps: int
    initial_state: tuple[float, ...]
    initial_spread: tuple[float, ...]
    max_tilt: float
    max_position_error: float
    max_attitude: float
    reward: Mapping[str, float]
    observe: str = "state"

    def episodes(self, num_envs: int, workers: int = 1) -> Any:
        """The Rust object holding ``num_envs`` vehicles of this configuration, stepped on
        ``workers`` threads."""
        s = self.scenario
        limits = {
            "max_tilt": self.max_tilt,
            "max_position_error": self.max_position_error,
            "max_attitude": self.max_attitude,
        }
        return _core.Episodes(
            flight_config(s),
            scenario_gains_config(s, "rbfnn-intsmc"),
            num_envs,
            self.action,
            self.decimation,
            self.max_steps,
            limits,
            dict(self.reward),
            self.observe,
            workers,
        )

    def draw_initial_states(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` initial states (uniform around ``initial_state``) and episode seeds from ``rng``."""
        u = rng.uniform(-1.0, 1.0, size=(n, 12))
        states = np.asarray(self.initial_state) + u * np.asarray(self.initial_spread)
        seeds = rng.integers(0, 2**63, size=n, dtype=np.uint64)
        return states, seeds


def _number(name: str, value: object) -> float:
    """``value`` as a float, finite and > 0: for ``policy_rate_hz`` and ``duration``, which only
    this module reads (it turns them into the core's ``decimation`` and ``max_steps``)."""
    v = check_real("", name, value)
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"{name} must be finite and > 0, got {value!r}", name)
    return v


def _from_the_core(check: Any) -> Any:
    """Run ``check`` (building the core's episodes); an error about a reward weight is named as
    the keyword argument is written, ``reward['alive']``."""
    try:
        return check()
    except ParameterError as exc:
        if exc.field is not None and exc.field.startswith("reward."):
            raise exc.renamed(f"reward[{exc.field[len('reward.') :]!r}]") from None
        raise


def _hover_scenario(base: Scenario | None, target: Sequence[float]) -> Scenario:
    """The hover task: the point ``target = (x, y, z, psi)`` as a constant reference."""
    if len(target) != 4:
        raise ParameterError(f"target must be (x, y, z, psi), got {target!r}")
    x, y, z, psi = (float(v) for v in target)
    point = Harmonic(omega=1.0, x=Axis(offset=x), y=Axis(offset=y), z=Axis(offset=z), psi=Axis(offset=psi))
    start = (x, y, z, 0.0, 0.0, psi) + (0.0,) * 6
    if base is None:
        return Scenario(name="hover", trajectory=point, initial_state=start, duration=10.0, uncertainty=False)
    return base.replace(trajectory=point, initial_state=start)


def make_config(
    task: str = "hover",
    *,
    vehicle: str | Vehicle | None = None,
    scenario: str | Scenario | None = None,
    action: str = "wrench",
    policy_rate_hz: float = 100.0,
    rate_hz: float | None = None,
    duration: float | None = None,
    target: Sequence[float] = (0.0, 0.0, 1.0, 0.0),
    initial_spread: Sequence[float] | None = None,
    max_tilt: float = 0.5,
    max_position_error: float = 2.0,
    max_attitude: float = 1.2,
    reward: Mapping[str, float] | None = None,
    attitude_gains: Gains | Mapping[str, float] | None = None,
    observe: str = "state",
) -> EnvConfig:
    """The configuration of an environment (the keyword arguments of ``gymnasium.make``).

    ``task``: ``"hover"`` holds ``target = (x, y, z, psi)``; ``"track"`` follows the reference of
    ``scenario`` (a shipped name or a :class:`~quadctl.Scenario`; default ``"crazyflie-helix"``)
    from its initial state. Hover flies ``vehicle`` (a preset name or a
    :class:`~quadctl.Vehicle`; default ``"crazyflie"``) on the ideal air of ``scenario`` if one is
    given; for track, ``vehicle`` replaces the scenario's. The scenario's plant comes along:
    rotors and motors, drag and wind, payload, sensors, disturbances, uncertainty.

    ``action``: one of :data:`ACTIONS`. ``policy_rate_hz``: policy steps per second;
    ``rate_hz``: the control rate at which the plant is stepped and the thrust and torques are
    held (default: the scenario's, else 500 Hz for a vehicle with rotors and 1 kHz for the
    paper's ideal plant); it must be a whole multiple of ``policy_rate_hz``. ``duration``: the
    episode (s; default 10 s for hover, the scenario's duration for track), after which it is
    truncated. ``initial_spread``: half-widths of the uniform draw of the initial state around
    the target or the scenario's initial state (12 values in the state's units). ``max_tilt``:
    the roll and pitch set point of the actions ``+-1`` in attitude mode (rad).
    ``max_position_error`` (m) and ``max_attitude`` (rad, roll or pitch): beyond them the episode
    terminates. ``reward``: weights overriding :data:`REWARD_WEIGHTS`. ``attitude_gains``: the
    gains of the IntSMC inner loop of the attitude mode, a :class:`~quadctl.Gains` or a dict of
    changes to the default: the scenario's (:meth:`quadctl.Scenario.gains_for`), which are the
    gain rule's for the vehicle at ``rate_hz`` (:meth:`quadctl.Vehicle.gains`; the paper's gains
    for the paper's ideal vehicle) unless the scenario names gains; on a ``vehicle`` that
    replaces the scenario's, always the rule's. ``observe``: one of :data:`OBSERVATIONS`, what
    the policy observes; ``"estimate"`` needs a scenario whose sensor suite carries an onboard
    estimator, ``"sensors"`` one with an IMU and a position sensor (``crazyflie-mocap``,
    ``hummingbird-gps-wind``). With an estimator on board, the actions are carried out on its
    estimate whatever the policy observes, as :func:`quadctl.simulate` flies a controller on it.
    """
    if task not in TASKS:
        raise ParameterError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
    if not isinstance(action, str):
        raise ParameterError(f"action must be one of {', '.join(ACTIONS)}, got {action!r}", "action")
    if not isinstance(observe, str):
        raise ParameterError(f"observe must be one of {', '.join(OBSERVATIONS)}, got {observe!r}", "observe")
    base = resolve_scenario(scenario) if isinstance(scenario, str) else scenario
    if base is not None and not isinstance(base, Scenario):
        raise ParameterError(f"scenario must be a shipped scenario's name or a quadctl.Scenario, got {base!r}")
    if task == "track" and base is None:
        base = resolve_scenario("crazyflie-helix")
    if task == "hover":
        s = _hover_scenario(base, target)
        if base is None or vehicle is not None:
            s = s.replace(vehicle=preset("crazyflie" if vehicle is None else vehicle), gains=GainRule())
    else:
        assert base is not None
        # Gains a scenario names are for its own vehicle: another vehicle flies the rule's.
        s = base if vehicle is None else base.replace(vehicle=preset(vehicle), gains=GainRule())
    if rate_hz is None:
        rate_hz = s.rate_hz if base is not None else (1000.0 if s.actuators is None else 500.0)
    rate_hz = _core.validate_rate(check_real("", "rate_hz", rate_hz))
    policy_rate_hz = _number("policy_rate_hz", policy_rate_hz)
    ratio = rate_hz / policy_rate_hz
    decimation = round(ratio)
    if decimation < 1 or abs(ratio - decimation) > 1e-9 * ratio:
        raise ParameterError(
            f"rate_hz = {rate_hz:g} must be a whole multiple of policy_rate_hz = {policy_rate_hz:g} "
            "(the policy acts every rate_hz / policy_rate_hz control periods)"
        )
    if duration is None:
        duration = 10.0 if task == "hover" else s.duration
    duration = _number("duration", duration)
    max_steps = max(1, round(duration * policy_rate_hz))
    s = s.replace(rate_hz=rate_hz, duration=max_steps * decimation / rate_hz)
    s = s.replace(gains=_attitude_gains(s, attitude_gains))
    spread = _HOVER_SPREAD if task == "hover" else _TRACK_SPREAD
    if initial_spread is not None:
        spread = tuple(float(v) for v in initial_spread)
        if len(spread) != 12 or not all(math.isfinite(v) and v >= 0 for v in spread):
            raise ParameterError(f"initial_spread must be 12 finite values >= 0, got {initial_spread!r}")
    tilt_bound = min(_core.ENVELOPE[3], _core.ENVELOPE[4])  # the core's flight envelope
    if max(abs(s.initial_state[3]) + spread[3], abs(s.initial_state[4]) + spread[4]) > tilt_bound:
        raise ParameterError(
            f"initial_spread: the initial roll and pitch must stay within {tilt_bound:g} rad (flight envelope)"
        )
    weights = _core.default_reward_weights()
    for key, value in (reward or {}).items():
        weights[key] = check_real("", f"reward[{key!r}]", value)  # names and ranges: the core's
    cfg = EnvConfig(
        task=task,
        scenario=s,
        action=action,
        policy_rate_hz=policy_rate_hz,
        decimation=decimation,
        max_steps=max_steps,
        initial_state=tuple(s.initial_state),
        initial_spread=spread,
        max_tilt=check_real("", "max_tilt", max_tilt),
        max_position_error=check_real("", "max_position_error", max_position_error),
        max_attitude=check_real("", "max_attitude", max_attitude),
        reward=weights,
        observe=observe,
    )
    # The core checks the rest (the action mode, the observation and the sensors it needs, the
    # limits, the reward weights' names and values, the plant at this rate) before any use.
    _from_the_core(lambda: cfg.episodes(1))
    return cfg


def _attitude_gains(s: Scenario, gains: Gains | Mapping[str, float] | None) -> Gains:
    """The inner loop's gains: ``gains`` itself, or the scenario's at its rate
    (:meth:`Scenario.gains_for`) with the changes ``gains`` holds."""
    if isinstance(gains, Gains):
        return gains
    return s.replace(gains=dict(gains or {})).gains_for("rbfnn-intsmc")


def _spaces(episodes: Any) -> tuple[spaces.Box, spaces.Box]:
    high = np.asarray(episodes.observation_bounds, dtype=np.float32)
    low = np.asarray(episodes.observation_lows, dtype=np.float32)
    observation = spaces.Box(low, high, dtype=np.float32)
    action = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return observation, action


def _check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        modes = ", ".join(map(repr, RENDER_MODES))
        raise ParameterError(f"render_mode must be None or one of {modes}, got {render_mode!r}", "render_mode")


def _render_metadata(metadata: dict[str, Any], cfg: EnvConfig) -> dict[str, Any]:
    """The class's metadata with ``render_fps``: one frame per policy step."""
    return {**metadata, "render_fps": cfg.policy_rate_hz}


RESET_OPTIONS = ("initial_state",)
"""The keys ``reset(options=...)`` takes; another (a misspelt one) is refused, not ignored."""


def _real_actions(action: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``action`` as a float64 array of ``shape``, or a :class:`ParameterError` saying why not:
    complex numbers are refused (numpy would drop their imaginary part), and so is any other
    shape (a (2, 2) action is not 4 commands)."""
    a = np.asarray(action)
    if np.iscomplexobj(a):
        raise ParameterError(f"{what} must be real numbers, got complex ones (their imaginary part would be lost)")
    if a.shape != shape:
        raise ParameterError(f"{what} must have shape {shape}, got {a.shape}")
    try:
        return a.astype(np.float64, copy=False)
    except (TypeError, ValueError):
        raise ParameterError(f"{what} must be numbers, got an array of {a.dtype}") from None


def _initial_states(cfg: EnvConfig, rng: np.random.Generator, n: int, options: dict | None) -> tuple:
    states, seeds = cfg.draw_initial_states(rng, n)
    unknown = sorted(set(options or {}) - set(RESET_OPTIONS))
    if unknown:
        raise ParameterError(f"reset: unknown option {unknown[0]!r}; the options are {', '.join(RESET_OPTIONS)}")
    if options and options.get("initial_state") is not None:
        given = np.asarray(options["initial_state"], dtype=np.float64)
        if given.shape not in ((12,), (n, 12)):
            raise ParameterError(f"options['initial_state'] must have shape (12,) or ({n}, 12), got {given.shape}")
        states = np.broadcast_to(given, (n, 12)).copy()
    return np.ascontiguousarray(states), seeds


class QuadEnv(gymnasium.Env):
    """One vehicle (docs/gym.md): ``QuadEnv(task="hover", **options)`` with the options of
    :func:`make_config`. ``reset(seed=..., options={"initial_state": s0})`` replays an episode bit
    for bit; ``info`` holds the time ``t`` (s) and the position error ``position_error`` (m).
    ``render_mode="rgb_array"``: :meth:`render` draws the vehicle (docs/gym.md)."""

    metadata = {"render_modes": RENDER_MODES}

    def __init__(self, task: str = "hover", render_mode: str | None = None, **options: Any) -> None:
        _check_render_mode(render_mode)
        self.config = make_config(task, **options)
        self._episodes = self.config.episodes(1)
        self.observation_space, self.action_space = _spaces(self._episodes)
        self.render_mode = render_mode
        self.metadata = _render_metadata(self.metadata, self.config)
        self._renderer = None if render_mode is None else EnvRenderer(self.config, 1)

    @property
    def hover_action(self) -> np.ndarray:
        """The action that holds a level hover of the nominal vehicle (float64, exact; zeros
        but in rotor-speed mode)."""
        return np.asarray(self._episodes.hover_action, dtype=np.float64)

    @property
    def state(self) -> np.ndarray:
        """The vehicle's true 12-state."""
        return self._episodes.states()[0]

    @property
    def estimate(self) -> np.ndarray:
        """The onboard estimator's 12-state (float64): what the actions are carried out on; a
        :class:`~quadctl.ParameterError` for a scenario without an estimator."""
        return self._episodes.estimates()[0]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        states, seeds = _initial_states(self.config, self.np_random, 1, options)
        self._episodes.reset(np.zeros(1, dtype=np.int64), states, seeds)
        if self._renderer is not None:
            self._renderer.clear()
            self._renderer.record(self._episodes.states())
        obs = self._episodes.observe()[0]
        return obs, self._info(obs)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = _real_actions(action, (4,), "action").reshape(1, 4)
        obs, reward, terminated, truncated = self._episodes.step(a)
        if self._renderer is not None:
            self._renderer.record(self._episodes.states())
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info(obs[0])

    def _info(self, obs: np.ndarray) -> dict[str, float]:
        if self.config.observe == "sensors":  # no position error in the observation: the true one
            error = float(self._episodes.position_errors()[0])
        else:
            error = float(np.linalg.norm(obs[0:3]))
        return {"t": float(self._episodes.times()[0]), "position_error": error}

    def render(self) -> np.ndarray | None:
        """The vehicle now, ``(360, 480, 3)`` uint8 (``render_mode="rgb_array"``; else None)."""
        if self._renderer is None:
            gymnasium.logger.warn("render() without a render_mode: make the environment with render_mode='rgb_array'")
            return None
        return self._renderer.frame(0, self._episodes.states()[0], float(self._episodes.times()[0]))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        super().close()


class QuadVecEnv(VectorEnv):
    """``num_envs`` vehicles stepped together in one call into Rust (docs/gym.md), numpy arrays in
    and out, with next-step autoreset: the step after an episode ends starts a new one (its
    action is ignored; reward 0, not terminated, not truncated). ``reset(seed=...)`` replays
    every vehicle's episodes bit for bit. ``workers``: the threads a step runs on (default 1;
    ``None`` for every usable core; capped to the cores with a warning, as a batch's); the
    vehicles split into equal runs, and the results are the same bits with any number.
    ``render_mode="rgb_array"``: :meth:`render` draws the first ``render_envs`` vehicles
    (default all), a frame each."""

    metadata = {"render_modes": RENDER_MODES, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        task: str = "hover",
        render_mode: str | None = None,
        render_envs: int | None = None,
        workers: int | None = 1,
        **options: Any,
    ) -> None:
        _check_render_mode(render_mode)
        threads = resolve_workers(workers)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ParameterError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_envs is None:
            render_envs = int(num_envs)
        if isinstance(render_envs, bool) or not isinstance(render_envs, (int, np.integer)) or render_envs < 1:
            raise ParameterError(f"render_envs must be an integer >= 1, got {render_envs!r}", "render_envs")
        self.config = make_config(task, **options)
        self.num_envs = int(num_envs)
        self.workers = threads
        self._episodes = self.config.episodes(self.num_envs, threads)
        self.single_observation_space, self.single_action_space = _spaces(self._episodes)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.metadata = _render_metadata(self.metadata, self.config)
        count = min(int(render_envs), self.num_envs)
        self._renderer = None if render_mode is None else EnvRenderer(self.config, count)
        self._ended = np.zeros(self.num_envs, dtype=np.bool_)
        self._all = np.arange(self.num_envs, dtype=np.int64)

    @property
    def states(self) -> np.ndarray:
        """The vehicles' true states ``(num_envs, 12)``."""
        return self._episodes.states()

    @property
    def estimates(self) -> np.ndarray:
        """The onboard estimator's states ``(num_envs, 12)`` float64 (a scenario with one)."""
        return self._episodes.estimates()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        states, seeds = _initial_states(self.config, self.np_random, self.num_envs, options)
        self._episodes.reset(self._all, states, seeds)
        self._ended[:] = False
        if self._renderer is not None:
            self._renderer.clear()
            self._renderer.record(self._episodes.states())
        return self._episodes.observe(), {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = _real_actions(actions, (self.num_envs, 4), "actions")  # refused before anything moves
        skip = None
        if self._ended.any():
            which = np.flatnonzero(self._ended)
            states, seeds = self.config.draw_initial_states(self.np_random, len(which))
            self._episodes.reset(which.astype(np.int64), states, seeds)
            skip = self._ended
            if self._renderer is not None:
                self._renderer.clear(which)
        obs, reward, terminated, truncated = self._episodes.step(a, skip)
        self._ended = terminated | truncated
        if self._renderer is not None:
            self._renderer.record(self._episodes.states())
        return obs, reward, terminated, truncated, {}

    def render(self) -> tuple[np.ndarray, ...] | None:
        """A frame ``(360, 480, 3)`` uint8 of each of the first ``render_envs`` vehicles, as a tuple
        (gymnasium's ``VectorEnv.render``); None without a render_mode."""
        if self._renderer is None:
            gymnasium.logger.warn("render() without a render_mode: make the environment with render_mode='rgb_array'")
            return None
        states, times = self._episodes.states(), self._episodes.times()
        return tuple(self._renderer.frame(k, states[k], float(times[k])) for k in range(self._renderer.count))

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()


class HoverEnv(QuadEnv):
    """``quadctl/Hover-v0``."""

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        super().__init__("hover", render_mode=render_mode, **options)


class TrackEnv(QuadEnv):
    """``quadctl/Track-v0``."""

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        super().__init__("track", render_mode=render_mode, **options)


class HoverVecEnv(QuadVecEnv):
    """``quadctl/Hover-v0``, vectorised."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **options: Any) -> None:
        super().__init__(num_envs, "hover", render_mode=render_mode, **options)


class TrackVecEnv(QuadVecEnv):
    """``quadctl/Track-v0``, vectorised."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **options: Any) -> None:
        super().__init__(num_envs, "track", render_mode=render_mode, **options)
