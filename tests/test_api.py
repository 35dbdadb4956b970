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
    env = multiseek.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    env.step({"seeker_0": 3})
    frame = env.render()
    assert frame is not None and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.dtype == np.uint8
    assert frame.std() > 0  # something was drawn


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
