"""The Gymnasium environments of quadctl.gym (docs/gym.md): gymnasium's own checker, random
rollouts, bit-for-bit seeding, and the physics behind the actions and the observation."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import quadctl  # noqa: E402
import quadctl.gym  # noqa: E402
from quadctl.gym import ACTIONS, ENV_IDS, QuadEnv, QuadVecEnv  # noqa: E402


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("vehicle", ["paper", "crazyflie", "x500"])
def test_every_environment_passes_the_gymnasium_checker_without_a_warning(env_id, action, vehicle):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(env_id, action=action, vehicle=vehicle)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium's logger warns through `warnings`
        check_env(env.unwrapped)
    assert env.observation_space.shape == (19,) and env.action_space.shape == (4,)
    env.close()


def test_the_vector_entry_point_builds_the_rust_vector_environment():
    envs = gymnasium.make_vec("quadctl/Track-v0", num_envs=5, vectorization_mode="vector_entry_point", action="rotors")
    assert isinstance(envs.unwrapped, QuadVecEnv) and envs.num_envs == 5
    assert envs.observation_space.shape == (5, 19) and envs.action_space.shape == (5, 4)
    assert envs.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    sync = gymnasium.make_vec("quadctl/Hover-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = sync.reset(seed=0)
    assert obs.shape == (2, 19)


def rollout(envs, actions):
    out = [envs.reset(seed=11)[0]]
    for a in actions:
        out.append(envs.step(a))
    return out


def test_random_actions_roll_out_with_next_step_autoreset():
    n, steps = 8, 400
    envs = gymnasium.make_vec("quadctl/Hover-v0", num_envs=n, vectorization_mode="vector_entry_point", duration=1.0)
    envs.action_space.seed(3)
    obs, _ = envs.reset(seed=3)
    assert obs.dtype == np.float32 and obs in envs.observation_space
    ended = np.zeros(n, dtype=bool)
    episodes = 0
    for _ in range(steps):
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert obs in envs.observation_space and np.isfinite(reward).all()
        assert reward.dtype == np.float64 and terminated.dtype == np.bool_
        # The step after an episode ends is the reset step: reward 0, neither flag.
        assert (reward[ended] == 0.0).all() and not (terminated | truncated)[ended].any()
        assert (reward[terminated] == -10.0).all()
        ended = terminated | truncated
        episodes += int(ended.sum())
    # Random actions crash the vehicles within the 1 s episodes, or they are truncated at 1 s.
    assert episodes >= steps * n // 101


def test_reset_with_a_seed_replays_every_episode_bit_for_bit():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(150, 4, 4)).astype(np.float32)
    options = {"scenario": "hummingbird-wind", "action": "attitude", "duration": 0.5}  # gusts and noise

    def make():
        return gymnasium.make_vec("quadctl/Track-v0", num_envs=4, vectorization_mode="vector_entry_point", **options)

    one, two = rollout(make(), actions), rollout(make(), actions)
    assert np.array_equal(one[0], two[0])
    for a, b in zip(one[1:], two[1:], strict=True):
        for x, y in zip(a[:4], b[:4], strict=True):
            assert np.array_equal(x, y)
    envs = make()
    assert np.array_equal(rollout(envs, actions[:1])[0], one[0])
    assert not np.array_equal(envs.reset(seed=12)[0], one[0])
    assert np.array_equal(envs.reset(seed=11)[0], one[0])
    # A single environment too.
    env = gymnasium.make("quadctl/Hover-v0", action="rotors")
    first = [env.reset(seed=5)[0]] + [env.step(a[0])[0] for a in actions[:50]]
    again = [env.reset(seed=5)[0]] + [env.step(a[0])[0] for a in actions[:50]]
    assert all(np.array_equal(x, y) for x, y in zip(first, again, strict=True))
    assert not np.array_equal(env.reset(seed=6)[0], first[0])


def test_the_single_and_the_vector_environment_fly_the_same_vehicle():
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.2, 0.2, size=(100, 4))
    s0 = quadctl.scenario("crazyflie-helix").initial_state
    env = QuadEnv("track", action="wrench")
    envs = QuadVecEnv(3, "track", action="wrench")
    obs, _ = env.reset(seed=0, options={"initial_state": s0})
    vobs, _ = envs.reset(seed=9, options={"initial_state": s0})
    assert np.array_equal(obs, vobs[0]) and np.array_equal(vobs[0], vobs[2])
    steps = 0
    for a in actions:
        obs, reward, term, trunc, _ = env.step(a)
        steps += 1
        vobs, vreward, vterm, vtrunc, _ = envs.step(np.tile(a, (3, 1)))
        assert np.array_equal(obs, vobs[1]) and reward == vreward[1] and (term, trunc) == (vterm[1], vtrunc[1])
        if term or trunc:  # the vector environment resets from a drawn state next
            break
    assert steps > 20


@pytest.mark.parametrize("vehicle", quadctl.vehicles())
@pytest.mark.parametrize("action", ACTIONS)
def test_the_hover_action_holds_a_hover_and_earns_the_alive_bonus(vehicle, action):
    env = QuadEnv("hover", vehicle=vehicle, action=action, target=(1.0, -2.0, 3.0, 0.5))
    obs, _ = env.reset(seed=0, options={"initial_state": (1.0, -2.0, 3.0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0)})
    assert np.abs(obs[:15]).max() == 0.0 and np.array_equal(obs[15:], env.hover_action.astype(np.float32))
    total = 0.0
    for _ in range(200):  # 2 s
        obs, reward, terminated, truncated, info = env.step(env.hover_action)
        total += reward
        assert not terminated and not truncated
    assert np.abs(obs[:12]).max() < 1e-5 and total == pytest.approx(200.0, abs=1e-3)
    assert info["t"] == pytest.approx(2.0) and info["position_error"] < 1e-5


def test_rotor_speed_actions_drive_the_motors_through_their_lag():
    env = QuadEnv("hover", vehicle="crazyflie", action="rotors")  # 72 ms motors, 2500 rad/s
    env.reset(seed=0, options={"initial_state": (0, 0, 1.0) + (0,) * 9})
    hover = env.hover_action
    env.step(hover)
    w0 = env.unwrapped._episodes.rotor_speeds()[0]
    v = quadctl.vehicle("crazyflie")
    assert np.allclose(w0, v.hover_speed, rtol=1e-12)
    env.step(np.ones(4))  # full speed for one 10 ms policy step
    w = env.unwrapped._episodes.rotor_speeds()[0]
    expected = 2500.0 - (2500.0 - v.hover_speed) * math.exp(-0.01 / 0.072)
    assert np.allclose(w, expected, rtol=1e-6)  # RK4 on the first-order lag
    assert env.state[8] > 0  # and it climbs


@pytest.mark.parametrize("vehicle", ["paper", "crazyflie", "hummingbird"])
def test_attitude_actions_sit_on_the_intsmc_attitude_law(vehicle):
    env = QuadEnv("hover", vehicle=vehicle, action="attitude", max_tilt=0.5)
    env.reset(seed=0, options={"initial_state": (0, 0, 1.0) + (0,) * 9})
    for _ in range(150):  # 1.5 s
        obs, *_ = env.step([0.0, 0.2, -0.1, 0.25])  # phi_r = 0.1, theta_r = -0.05, psi_r = 0 + pi/4
    phi, theta, psi = env.state[3:6]
    assert abs(phi - 0.1) < 5e-3 and abs(theta + 0.05) < 5e-3 and abs(psi - math.pi / 4) < 2e-2
    assert obs[3] == pytest.approx(-phi, abs=1e-6)  # the observation is reference - state
    # The inner loop flies with the gain rule's gains for the vehicle (the paper's for its own).
    assert env.config.scenario.gains == quadctl.vehicle(vehicle).gains(
        "rbfnn-intsmc", rate_hz=env.config.scenario.rate_hz
    )


def test_the_track_observation_is_the_error_against_the_scenarios_reference():
    s = quadctl.scenario("crazyflie-helix")
    env = QuadEnv("track", action="attitude")
    obs, _ = env.reset(seed=0, options={"initial_state": s.initial_state})
    for _ in range(150):  # 1.5 s
        obs, _, terminated, _, info = env.step(env.hover_action)
        assert not terminated
    r = quadctl.sample_reference(s.trajectory, info["t"])
    state = env.state
    assert np.allclose(obs[0:3], r[0:3] - state[0:3], atol=1e-6)
    assert np.allclose(obs[6:9], r[3:6] - state[6:9], atol=1e-6)
    assert np.allclose(obs[12:15], r[6:9], atol=1e-6)
    assert info["t"] == pytest.approx(1.5)


def test_leaving_the_limits_terminates_with_the_crash_reward_and_episodes_truncate():
    env = QuadEnv("hover", max_position_error=1.0, duration=0.05)
    env.reset(seed=0, options={"initial_state": (0, 0, 2.5) + (0,) * 9})
    _, reward, terminated, truncated, _ = env.step(env.hover_action)
    assert terminated and not truncated and reward == -10.0
    env.reset(seed=0, options={"initial_state": (0, 0, 1.0) + (0,) * 9})
    ends = [env.step(env.hover_action)[3] for _ in range(5)]
    assert ends == [False, False, False, False, True]


def test_actions_are_clipped_and_bad_configurations_are_refused():
    a, b = QuadEnv("hover"), QuadEnv("hover")
    s0 = {"initial_state": (0, 0, 1.0) + (0,) * 9}
    a.reset(seed=0, options=s0)
    b.reset(seed=0, options=s0)
    assert np.array_equal(a.step([5.0, -3.0, 0.1, 2.0])[0], b.step([1.0, -1.0, 0.1, 1.0])[0])
    with pytest.raises(quadctl.ParameterError, match=r"actions\[0\].*not finite"):
        a.step([np.nan, 0, 0, 0])
    with pytest.raises(quadctl.ParameterError, match="action must be one of"):
        QuadEnv("hover", action="torques")
    with pytest.raises(quadctl.ParameterError, match="whole multiple of policy_rate_hz"):
        QuadEnv("hover", policy_rate_hz=300.0)
    with pytest.raises(quadctl.ParameterError, match=r"reward must be one of alive, position, .*, got 'speed'"):
        QuadEnv("hover", reward={"speed": 1.0})
    with pytest.raises(quadctl.ParameterError, match="max_tilt"):
        QuadEnv("hover", max_tilt=2.0)
    with pytest.raises(quadctl.ParameterError, match="vehicle must be one of"):
        QuadEnv("hover", vehicle="cessna")
    with pytest.raises(quadctl.ParameterError, match="render_mode"):
        QuadEnv("hover", render_mode="human")
    envs = QuadVecEnv(2, "hover")
    envs.reset(seed=0)
    with pytest.raises(quadctl.ParameterError, match=r"shape \(2, 4\)"):
        envs.step(np.zeros((3, 4), dtype=np.float32))


@pytest.mark.parametrize(
    ("task", "options"),
    [
        ("hover", {"action": "wrench", "duration": 0.3}),  # short episodes: autoresets mid-run
        ("track", {"action": "attitude"}),
        ("track", {"scenario": "crazyflie-mocap", "action": "attitude", "observe": "sensors"}),
    ],
)
def test_a_vector_environment_on_more_workers_gives_the_same_bits(task, options):
    """Each vehicle's step is its own: 1, 2 or 3 threads (uneven runs of 37 vehicles) step the
    same episodes, resets and terminations included."""
    rng = np.random.default_rng(4)
    actions = rng.uniform(-1.0, 1.0, size=(60, 37, 4)).astype(np.float32)
    runs = []
    for workers in (1, 2, 3):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # more workers than this machine's cores
            envs = QuadVecEnv(37, task, workers=workers, **options)
        assert envs.workers == min(workers, quadctl.flights.workers.usable_cores())
        obs, _ = envs.reset(seed=11)
        out = [obs]
        for a in actions:
            obs, reward, terminated, truncated, _ = envs.step(0.3 * a)
            out += [obs, reward, terminated, truncated]
        out.append(envs.states)
        runs.append(out)
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            assert np.array_equal(a, b)
    if "duration" in options:  # the episodes ended and restarted within the run
        assert any(t.any() for t in runs[0][3:-1:4]) or any(t.any() for t in runs[0][4:-1:4])


@pytest.mark.parametrize("workers", [0, -1, 1.5, "2", True, 2000])
def test_bad_workers_for_a_vector_environment_are_refused_by_name(workers):
    with pytest.raises(quadctl.ParameterError, match=r"workers must be an integer in \[1, 1024\]"):
        QuadVecEnv(2, "hover", workers=workers)


def test_a_vector_environment_asks_for_every_core_with_none_and_warns_past_them():
    cores = quadctl.flights.workers.usable_cores()
    assert QuadVecEnv(2, "hover", workers=None).workers == cores
    envs = gymnasium.make_vec("quadctl/Hover-v0", num_envs=2, vectorization_mode="vector_entry_point", workers=1)
    assert envs.unwrapped.workers == 1
    with pytest.warns(UserWarning, match="more than the"):
        envs = QuadVecEnv(2, "hover", workers=cores + 1)
    assert envs.workers == cores


def pd_policy(obs: np.ndarray, max_tilt: float, kp: float = 4.0, kd: float = 3.0) -> np.ndarray:
    """The example of docs/gym.md: a PD on the observation, on top of the attitude mode (yaw 0)."""
    acc = kp * obs[..., 0:3] + kd * obs[..., 6:9] + obs[..., 12:15]
    g = 9.81
    a = np.stack([acc[..., 2] / g, -acc[..., 1] / g / max_tilt, acc[..., 0] / g / max_tilt, 0 * acc[..., 0]], -1)
    return np.clip(a, -1.0, 1.0)


def test_a_pd_policy_on_the_attitude_mode_flies_the_crazyflie_helix():
    envs = gymnasium.make_vec(
        "quadctl/Track-v0", num_envs=16, vectorization_mode="vector_entry_point", action="attitude"
    )
    tilt = envs.unwrapped.config.max_tilt
    obs, _ = envs.reset(seed=0)
    returns, errors = np.zeros(16), []
    for k in range(envs.unwrapped.config.max_steps):
        obs, reward, terminated, truncated, _ = envs.step(pd_policy(obs, tilt))
        returns += reward
        if k >= 100:  # after the first second
            errors.append(np.linalg.norm(obs[:, 0:3], axis=1))
        assert not terminated.any()
    assert truncated.all()  # all 16 flew the 30 s helix
    assert np.mean(errors) < 0.01 and np.max(errors) < 0.1
    assert (returns > 2900).all()


# --------------------------------------------------------------------------------------------
# Rendering (render_mode="rgb_array")
# --------------------------------------------------------------------------------------------


def _red_centroid(frame: np.ndarray) -> np.ndarray:
    """(column, row) of the mean of the pixels in the vehicle's nose colour (nothing else is red)."""
    r, g, b = (frame[:, :, i].astype(int) for i in range(3))
    rows, cols = np.nonzero((r > 150) & (g < 110) & (b < 110))
    assert len(rows) > 10
    return np.array([cols.mean(), rows.mean()])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rendering_environments_pass_the_checker_and_its_render_check(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(env_id, render_mode="rgb_array", vehicle="crazyflie")
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == 100.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    env.close()


def test_a_frame_shows_the_vehicle_where_it_is():
    env = QuadEnv("hover", render_mode="rgb_array", vehicle="crazyflie", target=(0.0, 0.0, 1.0, 0.0))
    at_target = (0.0, 0.0, 1.0) + (0.0,) * 9
    away = (0.45, -0.45, 0.6) + (0.0,) * 9
    env.reset(seed=0, options={"initial_state": at_target})
    f_target = env.render()
    view = env._renderer._view
    c_target = np.array(view.pixel((0.0, 0.0, 1.0)))
    env.reset(seed=0, options={"initial_state": away})
    f_away = env.render()
    c_away = np.array(view.pixel(away[:3]))
    assert (f_target != f_away).any()
    drawn_arm = view.scale * env.config.scenario.params.d
    arm = max(np.linalg.norm(np.array(view.pixel((drawn_arm, 0.0, 1.0))) - c_target), 3.0)
    assert np.linalg.norm(c_target - c_away) > 3 * arm  # far apart, in pixels too
    for frame, centre in ((f_target, c_target), (f_away, c_away)):
        assert np.linalg.norm(_red_centroid(frame) - centre) < 1.5 * arm
    env.reset(seed=0, options={"initial_state": at_target})
    assert np.array_equal(env.render(), f_target)  # the same state, the same frame


def test_the_trail_follows_the_steps_and_restarts_with_an_episode():
    env = QuadEnv("hover", render_mode="rgb_array", policy_rate_hz=50.0)
    env.reset(seed=1)
    renderer = env._renderer
    assert len(renderer.trail(0)) == 1
    for _ in range(80):
        env.step(env.hover_action)
    trail = renderer.trail(0)
    assert len(trail) == 50  # one second of policy steps
    assert np.array_equal(trail[-1], env.state[0:3])
    env.reset(seed=2)
    assert len(renderer.trail(0)) == 1 and np.array_equal(renderer.trail(0)[0], env.state[0:3])


def test_the_vector_environment_renders_a_frame_per_vehicle():
    n = 4
    envs = QuadVecEnv(n, "track", render_mode="rgb_array", render_envs=3, duration=0.2)
    s0 = np.array(envs.config.initial_state)
    starts = np.stack([s0, s0, s0 + np.eye(12)[0] * 0.5, s0])
    envs.reset(seed=0, options={"initial_state": starts})
    for _ in range(5):
        envs.step(np.zeros((n, 4), dtype=np.float32))
    frames = envs.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    assert all(f.shape == (360, 480, 3) and f.dtype == np.uint8 for f in frames)
    assert np.array_equal(frames[0], frames[1]) and not np.array_equal(frames[0], frames[2])
    # next-step autoreset starts the ended vehicles' trails anew
    for _ in range(30):
        _, _, terminated, truncated, _ = envs.step(np.zeros((n, 4), dtype=np.float32))
        if (terminated | truncated).any():
            break
    ended = np.flatnonzero(terminated | truncated)
    assert (ended < 3).any()  # the 0.2 s episodes end within the loop
    envs.step(np.zeros((n, 4), dtype=np.float32))
    for k in ended[ended < 3]:
        assert len(envs._renderer.trail(int(k))) == 1
    envs.close()


def test_render_mode_is_checked_and_without_one_there_is_nothing_to_render():
    with pytest.raises(quadctl.ParameterError, match="render_mode must be None or one of 'rgb_array'"):
        QuadVecEnv(2, "hover", render_mode="human")
    with pytest.raises(quadctl.ParameterError, match="render_envs"):
        QuadVecEnv(2, "hover", render_mode="rgb_array", render_envs=0)
    env = QuadEnv("hover")
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert env.render() is None


def test_not_rendering_never_loads_matplotlib():
    """render_mode=None: many steps of both environments and no drawing library in the process."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np, quadctl.gym as g\n"
        "env = g.QuadEnv('track'); env.reset(seed=0)\n"
        "for _ in range(500): env.step(env.hover_action)\n"
        "envs = g.QuadVecEnv(64, 'hover', duration=0.5); envs.reset(seed=0)\n"
        "a = np.zeros((64, 4), dtype=np.float32)\n"
        "for _ in range(2000): envs.step(a)\n"
        "assert env._renderer is None and envs._renderer is None\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'PIL')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
