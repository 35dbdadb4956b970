"""The env's contract: determinism over whole episodes, reset options, infos, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import multiseek
from multiseek.config import ScenarioConfig


def _episode(seed: int, **kwargs) -> list:
    env = multiseek.parallel_env(**kwargs)
    obs, infos = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [(obs, infos)]
    for a in env.agents:
        env.action_space(a).seed(int(rng.integers(2**31)))
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        trace.append(env.step(actions))
    return trace


def _assert_same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_same(a[k], b[k])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:  # a value not defined yet (an episode_* metric before the end) is NaN in both
        assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"n_seekers": 2, "target_motion": "waypoints"},
        {"learned_target": True, "action_mode": "continuous"},
        {"obs_mode": "rich", "target_motion": "flee", "resampler": "residual"},
    ],
)
def test_same_seed_same_episode_bit_for_bit(kwargs: dict) -> None:
    first, second = _episode(11, **kwargs), _episode(11, **kwargs)
    assert len(first) == 101
    _assert_same(first, second)
    third = _episode(12, **kwargs)
    assert not np.array_equal(first[-1][0]["seeker_0"], third[-1][0]["seeker_0"])


def test_reset_without_seed_continues_the_generator() -> None:
    """``reset()`` after ``reset(seed=3)`` draws the next episode of seed 3's generator: a
    new episode, the same one in any env that took the same resets."""
    env, other = multiseek.parallel_env(), multiseek.parallel_env()
    env.reset(seed=3)
    a = env.simulator.state.targets.copy()
    env.reset()
    b = env.simulator.state.targets.copy()
    other.reset(seed=3)
    np.testing.assert_array_equal(other.simulator.state.targets, a)
    other.reset()
    np.testing.assert_array_equal(other.simulator.state.targets, b)
    np.testing.assert_array_equal(other.simulator.belief.particles, env.simulator.belief.particles)
    assert not np.array_equal(a, b)  # the second reset is another episode
    env.reset(seed=3)
    np.testing.assert_array_equal(env.simulator.state.targets, a)


def test_reset_options_fix_the_initial_states() -> None:
    env = multiseek.parallel_env(n_seekers=2)
    seekers = [[10.0, 20.0, math.pi], [30.0, 40.0, 0.5]]
    targets = [[150.0, 160.0, 1.0, -1.0]]
    with pytest.warns(UserWarning, match=r"unknown reset option\(s\) 'other' ignored"):
        env.reset(seed=0, options={"seekers": seekers, "targets": targets, "other": 1})
    obs, _ = env.reset(seed=0, options={"seekers": seekers, "targets": targets})
    np.testing.assert_allclose(env.simulator.state.seekers[0], seekers)
    np.testing.assert_allclose(env.simulator.state.targets[0], targets)
    np.testing.assert_allclose(obs["seeker_0"][:3], seekers[0])
    with pytest.raises(ValueError, match="seekers"):
        env.reset(options={"seekers": [[1, 2, 3]]})
    with pytest.raises(ValueError, match="targets"):
        env.reset(options={"targets": [[500.0, 0.0, 0.0, 0.0]]})


def test_infos_describe_the_state_after_the_step() -> None:
    env = multiseek.parallel_env(n_targets=2)
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({"seeker_0": 0})
    info = infos["seeker_0"]
    sim = env.simulator
    assert set(info) >= {
        "measurement",
        "entropy",
        "collision_penalty",
        "tracking_error",
        "estimate",
        "true_distance",
        "filter_reset",
    }
    assert info["measurement"].shape == (2,)
    assert np.all((info["measurement"] >= 0) & (info["measurement"] < 2 * math.pi))
    assert info["estimate"].shape == (2, 4)
    d = np.linalg.norm(sim.state.targets[0, :, :2] - sim.state.seekers[0, 0, :2], axis=1)
    np.testing.assert_allclose(info["true_distance"], d)
    # SPEC 4: r = -(mean_j H_j + lambda * sum_j C_ij)
    assert rewards["seeker_0"] == pytest.approx(-(info["entropy"] + info["collision_penalty"]))


def test_collision_penalty_is_belief_mass_within_d() -> None:
    env = multiseek.parallel_env(target_motion="stationary", collision_weight=2.0)
    env.reset(seed=0, options={"targets": [[100.0, 105.0, 0, 0]]})
    belief = env.simulator.belief
    belief.state[0, 0, 0, :1000] = 100.0  # half the particles on the seeker
    belief.state[1, 0, 0, :1000] = 100.0
    belief.state[0, 0, 0, 1000:] = 10.0
    belief.state[1, 0, 0, 1000:] = 10.0
    c = belief.mass_within(env.simulator.state.seekers, 15.0)
    assert c[0, 0, 0] == pytest.approx(0.5)


def test_observation_paper_layout() -> None:
    env = multiseek.parallel_env(n_seekers=2, n_targets=2)
    obs, _ = env.reset(seed=1)
    assert obs["seeker_0"].shape == (3 + 4 * 2 + 2,)
    est = env.simulator.belief.estimate()[0]
    np.testing.assert_allclose(obs["seeker_0"][3:11], est.ravel(), rtol=1e-5)
    np.testing.assert_allclose(obs["seeker_0"][11:], env.simulator.state.seekers[0, 1, :2])


# ----------------------------------------------------------------- bad input
def _fresh(**kwargs):
    env = multiseek.parallel_env(**kwargs)
    env.reset(seed=5)
    return env


@pytest.mark.parametrize(
    ("actions", "match"),
    [
        ({}, "missing \\['seeker_0'\\]"),
        ({"seeker_0": 1, "seeker_9": 1}, "unknown \\['seeker_9'\\]"),
        ({"seeker_0": 13}, "seeker_0"),
        ({"seeker_0": -1}, "seeker_0"),
        ({"seeker_0": 2.5}, "seeker_0"),
        ({"seeker_0": True}, "seeker_0"),
        ({"seeker_0": "north"}, "seeker_0"),
    ],
)
def test_bad_discrete_actions_rejected_state_unchanged(actions: dict, match: str) -> None:
    env, twin = _fresh(), _fresh()
    with pytest.raises(ValueError, match=match):
        env.step(actions)
    a = env.step({"seeker_0": 4})
    b = twin.step({"seeker_0": 4})
    _assert_same(a, b)


@pytest.mark.parametrize(
    "action",
    [[np.nan, 0.0], [np.inf, 0.0], [1.5, 0.0], [0.0, -1.01], [0.1, 0.2, 0.3], "x"],
)
def test_bad_continuous_actions_rejected_state_unchanged(action) -> None:
    env, twin = _fresh(action_mode="continuous"), _fresh(action_mode="continuous")
    with pytest.raises(ValueError, match="seeker_0"):
        env.step({"seeker_0": action})
    ok = np.array([0.3, -0.4], np.float32)
    _assert_same(env.step({"seeker_0": ok}), twin.step({"seeker_0": ok}))


def test_bad_target_action_names_the_target() -> None:
    env = _fresh(learned_target=True)
    with pytest.raises(ValueError, match="target_0"):
        env.step({"seeker_0": 1, "target_0": 99})


def test_step_before_reset_and_after_end() -> None:
    env = multiseek.parallel_env(max_steps=2)
    with pytest.raises(ValueError, match="before reset"):
        env.step({"seeker_0": 1})
    env.reset(seed=0)
    env.step({"seeker_0": 1})
    env.step({"seeker_0": 1})
    with pytest.raises(ValueError, match="after the episode ended"):
        env.step({"seeker_0": 1})


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("n_particles", 0),
        ("n_seekers", -1),
        ("area_size", -5.0),
        ("dt", float("nan")),
        ("safe_distance", float("inf")),
        ("collision_weight", -1.0),
        ("target_motion", "teleport"),
        ("sensor", "radar"),
        ("resampler", "magic"),
        ("action_mode", "joystick"),
        ("obs_mode", "pixels"),
        ("belief", "kalman"),
        ("max_steps", 2.5),
        ("fov_alpha", 1.5),
        ("backend", "jax"),
        ("device", "cuda"),
    ],
)
def test_invalid_config_field_named(field: str, value) -> None:
    with pytest.raises(ValueError, match=field):
        ScenarioConfig(**{field: value})
    with pytest.raises(ValueError, match=field):
        multiseek.parallel_env(**{field: value})


def test_unknown_config_keyword_and_render_mode() -> None:
    with pytest.raises(ValueError, match="warp_speed"):
        multiseek.parallel_env(warp_speed=9)
    with pytest.raises(ValueError, match="render_mode"):
        multiseek.parallel_env(render_mode="vr")


def test_config_keyword_and_object_combine() -> None:
    cfg = ScenarioConfig(n_seekers=2)
    env = multiseek.parallel_env(config=cfg, max_steps=7)
    assert env.config.n_seekers == 2 and env.config.max_steps == 7
    assert env.possible_agents == ["seeker_0", "seeker_1"]
    env = multiseek.parallel_env(n_seekers=2, n_targets=2, learned_target=True)
    assert env.possible_agents == ["seeker_0", "seeker_1", "target_0", "target_1"]


def test_belief_view_is_read_only_and_has_no_truth() -> None:
    env = _fresh()
    view = env.belief_view("seeker_0")
    with pytest.raises(ValueError):
        view.particles[0, 0, 0] = 1.0
    assert not hasattr(view, "targets")
