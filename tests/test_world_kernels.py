"""The compiled world step (``world.kernels``) gives the numpy functions' numbers bit for bit:
``move_seekers``, ``move_targets`` and the bearing readings on random inputs (walls crossed,
zero and over-long velocities, any ``dt``), and whole episodes with the kernels on and off."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from multiseek.belief import kernels
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.sim import Simulator
from multiseek.world import dynamics
from multiseek.world import kernels as world_kernels
from multiseek.world.sensors import BearingSensor

if os.environ.get("CI") == "true":  # CI installs the fast extra: a missing numba is a failure
    import numba  # noqa: F401
else:
    pytest.importorskip("numba")

pytestmark = pytest.mark.skipif(
    not world_kernels.hypot_and_mod_match_numpy(),
    reason="numpy's float64 hypot or mod are not libm's here",
)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit (signed zeros and NaN payloads included)."""
    return a.shape == b.shape and bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


@settings(max_examples=60, deadline=None)
@given(
    batch=st.integers(1, 4),
    n_seekers=st.integers(1, 3),
    n_targets=st.integers(1, 3),
    dt=st.sampled_from([1.0, 0.5, 2.0, 0.1]),
    area=st.sampled_from([200.0, 30.0, 5.0]),
    seed=st.integers(0, 2**31),
    clip=st.booleans(),
)
def test_move_and_read_equals_the_numpy_functions(
    batch: int, n_seekers: int, n_targets: int, dt: float, area: float, seed: int, clip: bool
) -> None:
    rng = np.random.default_rng(seed)
    config = ScenarioConfig(
        area_size=area, patrol_margin=area / 4, dt=dt, n_seekers=n_seekers, n_targets=n_targets
    )
    seekers = np.empty((batch, n_seekers, 3))
    seekers[..., :2] = rng.uniform(0, area, (batch, n_seekers, 2))
    seekers[..., 2] = rng.uniform(0, 2 * np.pi, (batch, n_seekers))
    seekers[0, 0, :2] = [0.0, area]  # on the walls
    u = rng.uniform(-1.2, 1.2, (batch, n_seekers, 2))  # norms up to 1.7: clipped
    u[0, 0] = 0.0  # holding keeps the heading
    if n_seekers > 1:
        u[0, 1] = dynamics.DISCRETE_VELOCITIES[3]
    targets = np.empty((batch, n_targets, 4))
    targets[..., :2] = rng.uniform(0, area, (batch, n_targets, 2))
    targets[..., 2:] = rng.uniform(-20, 20, (batch, n_targets, 2))  # bounce off the walls
    velocity = rng.uniform(-20, 20, (batch, n_targets, 2))
    noise = rng.standard_normal((batch, n_seekers, n_targets)) * 50  # wraps several turns
    sensor = BearingSensor(config.bearing_sigma)

    moved_seekers = dynamics.move_seekers(seekers, u, config)
    moved_targets = dynamics.move_targets(targets, velocity, config, clip=clip)
    readings = sensor.readings_from_noise(moved_seekers, moved_targets, noise)

    compiled = world_kernels.get()
    out_seekers, out_targets = np.empty_like(seekers), np.empty_like(targets)
    out_readings = np.empty(noise.shape)
    world_kernels.move_and_read(
        seekers, u, targets, velocity, noise, config.seeker_speed, dt, area, sensor.sigma, clip,
        out_seekers, out_targets, out_readings,
    )  # fmt: skip
    assert _same(out_seekers, moved_seekers)
    assert _same(out_targets, moved_targets)
    assert _same(out_readings, readings)
    assert np.all((out_readings >= 0) & (out_readings < 2 * np.pi))
    # the two paths, whichever move_and_read took here: in one call where the C library's
    # atan2 is numpy's; else move, numpy's arctan2 and read (numpy's AVX-512 loop)
    split_seekers, split_targets = np.empty_like(seekers), np.empty_like(targets)
    split_readings = np.empty(noise.shape)
    steps, offsets = np.empty((2, batch, n_seekers)), np.empty((2, *noise.shape))
    compiled["move"](
        seekers, u, targets, velocity, config.seeker_speed, dt, area, clip,
        split_seekers, split_targets, steps, offsets,
    )  # fmt: skip
    compiled["read"](
        seekers, steps, np.arctan2(steps[1], steps[0]), np.arctan2(offsets[1], offsets[0]),
        noise, sensor.sigma, split_seekers, split_readings,
    )  # fmt: skip
    assert _same(split_seekers, moved_seekers)
    assert _same(split_targets, moved_targets)
    assert _same(split_readings, readings)
    if world_kernels.atan2_matches_numpy():
        one_seekers, one_targets = np.empty_like(seekers), np.empty_like(targets)
        one_readings = np.empty(noise.shape)
        compiled["move_and_read"](
            seekers, u, targets, velocity, noise, config.seeker_speed, dt, area, sensor.sigma,
            clip, one_seekers, one_targets, one_readings,
        )  # fmt: skip
        assert _same(one_seekers, moved_seekers)
        assert _same(one_targets, moved_targets)
        assert _same(one_readings, readings)

    estimate = rng.uniform(0, area, (batch, n_targets, 4))
    error, distance = np.empty((batch, n_targets)), np.empty((batch, n_seekers, n_targets))
    collided = np.empty(batch, dtype=bool)
    safe = area / 3
    compiled["distances"](out_seekers, out_targets, estimate, safe, error, distance, collided)
    t, s = out_targets, out_seekers
    assert _same(error, np.hypot(t[..., 0] - estimate[..., 0], t[..., 1] - estimate[..., 1]))
    expected = np.hypot(t[:, None, :, 0] - s[:, :, None, 0], t[:, None, :, 1] - s[:, :, None, 1])
    assert _same(distance, expected)
    assert np.array_equal(collided, (expected < safe).reshape(batch, -1).any(axis=1))


def _episode(config: ScenarioConfig, seed: int) -> list[tuple]:
    """Every step's state, readings, scores, observations and rewards of one PettingZoo episode
    under random actions."""
    env = MultiSeekEnv(config=config)
    observations, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed + 1)
    steps = []
    while env.agents:
        actions = {}
        for agent in env.agents:
            mode = config.action_mode if agent.startswith("seeker") else "continuous"
            discrete = mode == "discrete"
            actions[agent] = (
                int(rng.integers(0, 13)) if discrete else rng.uniform(-1, 1, 2).astype(np.float32)
            )
        observations, rewards, _, _, _ = env.step(actions)
        sim = env._sim
        steps.append(
            (
                sim.state.seekers.copy(),
                sim.state.targets.copy(),
                sim.measurements.copy(),
                sim.tracking_error.copy(),
                sim.true_distance.copy(),
                *[o.copy() for o in observations.values()],
                np.array(list(rewards.values())),
            )
        )
    steps.append(tuple(np.array([v]) for v in env.episode_metrics().values() if v is not None))
    return steps


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"n_seekers": 3, "target_motion": "constant_velocity"},
        {"n_seekers": 2, "n_targets": 2, "action_mode": "continuous", "target_motion": "flee"},
        {"learned_target": True, "action_mode": "continuous", "dt": 0.5, "area_size": 60.0},
        {"target_motion": "waypoints", "max_steps": 40, "n_particles": 300},
    ],
)
def test_episodes_are_the_same_with_and_without_the_world_kernels(kwargs: dict) -> None:
    config = ScenarioConfig(**kwargs)
    before = kernels.enabled()
    try:
        runs = []
        for flag in (True, False):
            kernels.set_enabled(flag)  # the filter's and the world's kernels
            assert world_kernels.enabled() is flag
            runs.append(_episode(config, seed=3))
    finally:
        kernels.set_enabled(before)
    assert len(runs[0]) == len(runs[1])
    for step_on, step_off in zip(*runs, strict=True):
        for a, b in zip(step_on, step_off, strict=True):
            assert np.array_equal(a, b)


def test_without_numba_the_numpy_functions_run_and_say_why() -> None:
    """Where numba does not import, neither the world's nor the filter's kernels load, both say
    why, and the env steps on the numpy functions with the same episode as the kernels give
    (a fresh process in which ``import numba`` fails)."""
    import subprocess

    code = """
import sys
sys.modules["numba"] = None  # import numba raises ModuleNotFoundError
import numpy as np
from multiseek.belief import kernels
from multiseek.world import kernels as world_kernels
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
assert not world_kernels.enabled() and not kernels.enabled()
assert "numba not importable: ModuleNotFoundError" in kernels.describe(), kernels.describe()
try:
    world_kernels.get()
except RuntimeError as err:
    assert "numba kernels unavailable: ModuleNotFoundError" in str(err), err
else:
    raise AssertionError("get() without numba")
sim = Simulator(ScenarioConfig(n_seekers=2), 1)
sim.reset([np.random.default_rng(4)])
for _ in range(5):
    sim.step(np.full((1, 2, 2), 0.6))
print(repr(sim.state.seekers.tobytes().hex() + sim.measurements.tobytes().hex()))
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    sim = Simulator(ScenarioConfig(n_seekers=2), 1)
    sim.reset([np.random.default_rng(4)])
    assert world_kernels.enabled()
    for _ in range(5):
        sim.step(np.full((1, 2, 2), 0.6))
    assert out.strip() == repr(sim.state.seekers.tobytes().hex() + sim.measurements.tobytes().hex())
