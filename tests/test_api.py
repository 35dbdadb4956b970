"""The peer suites: PettingZoo's, Gymnasium's and Stable-Baselines3's own checkers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from pettingzoo.test import api_test, parallel_api_test, render_test
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import multiseek
from baselines.base import make


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"n_seekers": 2},
        {"learned_target": True},
        {"n_seekers": 2, "learned_target": True, "action_mode": "continuous"},
        {"obs_mode": "rich", "n_targets": 2},
        {"obs_mode": "grid", "entropy_bins": 20, "n_particles": 300},
        {"sensor": "fov"},
    ],
)
def test_parallel_api_test(kwargs: dict) -> None:
    parallel_api_test(multiseek.parallel_env(**kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", [{}, {"n_seekers": 2, "learned_target": True}])
def test_aec_api_test(kwargs: dict) -> None:
    api_test(multiseek.env(**kwargs), num_cycles=200)


def test_render_test() -> None:
    render_test(lambda render_mode=None: multiseek.env(render_mode=render_mode))


def test_rgb_array_frame() -> None:
    """The frame draws the seeker's latest pose in its colour (``render.SEEKER_COLOURS[0]``,
    opaque) and the true target as a red x, each at its own position on the map (projected
    through the frame's axes), on a white background."""
    from matplotlib.colors import to_rgb

    from multiseek import render

    env = multiseek.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    env.step({"seeker_0": 3})
    frame = env.render()
    assert frame is not None and frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert env._renderer is not None
    ax = env._renderer.ax

    def drawn_near(north: float, east: float, colour: str) -> bool:
        """Whether one of the 3 x 3 pixels around the map point has ``colour`` (within 2)."""
        x, y = ax.transData.transform((east, north))
        row, col = round(frame.shape[0] - y), round(x)
        pixels = frame[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3).astype(int)
        rgb = np.round(255 * np.array(to_rgb(colour))).astype(int)
        return bool(np.any(np.abs(pixels - rgb).max(axis=1) <= 2))

    north, east, heading = env.simulator.state.seekers[0, 0]
    assert (north, east, heading) == (100.0, 105.0, np.pi / 2)  # one step east from the centre
    assert drawn_near(north, east, render.SEEKER_COLOURS[0])
    assert not drawn_near(north, east, "red")
    target = env.simulator.state.targets[0, 0]
    assert drawn_near(target[0], target[1], "red")
    assert not drawn_near(target[0], target[1], render.SEEKER_COLOURS[0])
    assert drawn_near(195.0, 5.0, "white")  # the map's top-left corner: nothing there


@pytest.mark.parametrize("action_mode", ["discrete", "continuous"])
@pytest.mark.parametrize("n_seekers", [1, 2])
@pytest.mark.parametrize("learned", [False, True])
def test_seeker_env_checkers(action_mode: str, n_seekers: int, learned: bool) -> None:
    kwargs = {"action_mode": action_mode, "n_seekers": n_seekers}
    if learned:
        cfg = multiseek.ScenarioConfig(**kwargs, learned_target=True)
        policy = make("random", cfg.replace(action_mode=cfg.target_actions), seed=1)
        env = multiseek.SeekerEnv(target_policy=policy, **kwargs)
    else:
        env = multiseek.SeekerEnv(**kwargs)
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)


@pytest.mark.parametrize("action_mode", ["discrete", "continuous"])
def test_target_env_checkers(action_mode: str) -> None:
    cfg = multiseek.ScenarioConfig(action_mode=action_mode)
    env = multiseek.TargetEnv(seeker_policy=make("circle", cfg), config=cfg)
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)


def test_registered_with_gymnasium() -> None:
    env = gym.make("multiseek/Seeker-v0", action_mode="continuous")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)


def test_agents_emptied_at_end_and_spaces_cached() -> None:
    env = multiseek.parallel_env(max_steps=3)
    assert env.observation_space("seeker_0") is env.observation_space("seeker_0")
    env.reset(seed=1)
    for _ in range(3):
        _, _, _, trunc, _ = env.step({a: 12 for a in env.agents})
    assert env.agents == []
    assert trunc == {"seeker_0": True}
    assert set(env.episode_metrics()) >= {
        "tracking_error",
        "tracking_error_settled",
        "collision_rate",
        "average_cost",
        "time_to_localize",
    }
