"""Physics with known answers (SPEC 1-2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import multiseek
from multiseek.config import ScenarioConfig
from multiseek.world.dynamics import initial_targets, move_seekers
from multiseek.world.sensors import BearingSensor

SIGMA = math.radians(5.0)


def _bearings(seeker: list[float], target: list[float], draws: int = 2000) -> np.ndarray:
    sensor = BearingSensor(SIGMA)
    rng = np.random.default_rng(0)
    seekers = np.array([[seeker]])
    targets = np.array([[target]])
    return np.array([sensor.sample(rng, seekers, targets)[0, 0, 0] for _ in range(draws)])


def test_target_due_east_reads_90_degrees() -> None:
    z = _bearings([100, 100, 0.0], [100, 150, 0, 0])
    assert np.degrees(np.median(z)) == pytest.approx(90.0, abs=0.5)
    assert np.degrees(np.std(z)) == pytest.approx(5.0, rel=0.1)


def test_bearing_is_relative_to_heading() -> None:
    z = _bearings([100, 100, math.pi / 2], [100, 150, 0, 0])  # heading east, target east
    wrapped = np.degrees(np.angle(np.exp(1j * z)))
    assert np.median(wrapped) == pytest.approx(0.0, abs=0.5)


def test_target_due_north_reads_near_0_or_360() -> None:
    z = np.degrees(_bearings([100, 100, 0.0], [150, 100, 0, 0]))
    assert np.all((z < 30) | (z > 330))
    assert np.any(z < 5) and np.any(z > 355)  # both sides of the wrap occur
    assert np.all((z >= 0) & (z < 360))


def test_filter_is_not_hurt_by_the_wrap() -> None:
    """Two seekers see a stationary target due north of one of them: readings straddle 0/360."""
    errors = []
    for seed in range(5):
        env = multiseek.parallel_env(n_seekers=2, target_motion="stationary")
        env.reset(
            seed=seed,
            options={"seekers": [[60, 100, 0.0], [100, 60, 0.0]], "targets": [[100, 100, 0, 0]]},
        )
        for _ in range(10):
            _, _, _, _, infos = env.step({"seeker_0": 12, "seeker_1": 12})
        errors.append(infos["seeker_0"]["tracking_error"])
    assert np.median(errors) < 5.0


def test_seeker_moves_5_m_per_step_and_holds_on_12() -> None:
    env = multiseek.parallel_env()
    env.reset(seed=0)
    start = env.simulator.state.seekers[0, 0].copy()
    env.step({"seeker_0": 3})  # heading 90 deg: due east
    moved = env.simulator.state.seekers[0, 0]
    assert moved[0] == pytest.approx(start[0], abs=1e-9)
    assert moved[1] - start[1] == pytest.approx(5.0)
    assert moved[2] == pytest.approx(math.pi / 2)
    env.step({"seeker_0": 12})
    held = env.simulator.state.seekers[0, 0]
    np.testing.assert_allclose(held, moved)  # position and heading kept


def test_each_discrete_heading() -> None:
    cfg = ScenarioConfig()
    for k in range(12):
        u = np.array([[[math.cos(math.radians(30 * k)), math.sin(math.radians(30 * k))]]])
        out = move_seekers(np.array([[[100.0, 100.0, 0.0]]]), u, cfg)[0, 0]
        assert np.hypot(out[0] - 100, out[1] - 100) == pytest.approx(5.0)
        assert math.degrees(out[2]) == pytest.approx(30 * k, abs=1e-9)


def test_continuous_velocity_is_norm_clipped() -> None:
    env = multiseek.parallel_env(action_mode="continuous")
    env.reset(seed=0)
    env.step({"seeker_0": np.array([1.0, 1.0], np.float32)})
    s = env.simulator.state.seekers[0, 0]
    assert np.hypot(s[0] - 100, s[1] - 100) == pytest.approx(5.0)
    assert math.degrees(s[2]) == pytest.approx(45.0)


def test_patrol_starts_on_inner_corner_and_moves_along_edge() -> None:
    cfg = ScenarioConfig()
    seen = set()
    for seed in range(200):
        targets, _ = initial_targets(np.random.default_rng(seed), cfg)
        n, e, vn, ve = targets[0]
        assert n in (10.0, 190.0) and e in (10.0, 190.0)
        assert math.hypot(vn, ve) == pytest.approx(1.7)
        assert (vn == 0) != (ve == 0)  # along one edge
        # toward the adjacent corner (inward along the edge)
        assert (vn > 0) == (n == 10.0) if vn else (ve > 0) == (e == 10.0)
        seen.add((n, e, np.sign(vn), np.sign(ve)))
    assert len(seen) == 8  # 4 corners x 2 edges
    env = multiseek.parallel_env()
    env.reset(seed=3)
    before = env.simulator.state.targets[0, 0].copy()
    env.step({"seeker_0": 12})
    after = env.simulator.state.targets[0, 0]
    assert np.hypot(*(after[:2] - before[:2])) == pytest.approx(1.7)


def test_episode_truncates_after_100_steps() -> None:
    env = multiseek.parallel_env()
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terms, truncs, _ = env.step({"seeker_0": 12})
        steps += 1
        assert not any(terms.values())
    assert steps == 100 and all(truncs.values())


@pytest.mark.parametrize("motion", ["constant_velocity", "stationary", "waypoints", "flee"])
def test_scripted_motions_stay_in_area_at_speed(motion: str) -> None:
    env = multiseek.parallel_env(target_motion=motion)
    env.reset(seed=5)
    prev = env.simulator.state.targets[0, 0].copy()
    while env.agents:
        env.step({"seeker_0": int(np.random.default_rng(len(env.agents)).integers(13))})
        t = env.simulator.state.targets[0, 0]
        assert 0 <= t[0] <= 200 and 0 <= t[1] <= 200
        step = float(np.hypot(*(t[:2] - prev[:2])))
        assert step <= 1.7 + 1e-9
        if motion == "stationary":
            assert step == 0
        prev = t.copy()


@pytest.mark.parametrize("compiled", [True, False])
def test_a_learned_target_is_clipped_to_the_area_not_bounced(compiled: bool) -> None:
    """SPEC 1: seekers and targets are clipped to the area. A learned target flown north into
    the north wall from 199.5 m reaches 200 m (0.5 m flown: 0.5 m/s) and then rests there at
    0 m/s, while its east velocity is kept; a scripted target still bounces off it."""
    from multiseek.belief import kernels

    before = kernels.enabled()
    kernels.set_enabled(compiled)  # the world's kernels with the filter's
    try:
        env = multiseek.parallel_env(learned_target=True, target_action_mode="continuous")
        env.reset(seed=0, options={"targets": [[199.5, 100.0, 0.0, 0.0]]})
        flown = []
        for _ in range(3):
            env.step({"seeker_0": 12, "target_0": np.array([0.6, 0.8], dtype=np.float32)})
            flown.append(env.simulator.state.targets[0, 0].copy())
        assert np.allclose(flown[0], [200.0, 101.36, 0.5, 1.36])
        assert np.allclose(flown[1], [200.0, 102.72, 0.0, 1.36])
        assert np.allclose(flown[2], [200.0, 104.08, 0.0, 1.36])
        env.close()
        scripted = multiseek.parallel_env(target_motion="constant_velocity")
        scripted.reset(seed=0, options={"targets": [[199.5, 100.0, 1.7, 0.0]]})
        scripted.step({"seeker_0": 12})
        assert np.allclose(scripted.simulator.state.targets[0, 0], [198.8, 100.0, -1.7, 0.0])
    finally:
        kernels.set_enabled(before)


def test_flee_moves_away_from_the_seeker() -> None:
    env = multiseek.parallel_env(target_motion="flee")
    env.reset(seed=0, options={"targets": [[100, 120, 0, 0]]})
    env.step({"seeker_0": 12})
    t = env.simulator.state.targets[0, 0]
    assert t[1] == pytest.approx(121.7)  # seeker at (100, 100): due east is away


# --------------------------------------------------------------- a mixture of target motions
def test_a_target_motion_mixture_draws_each_episodes_motion_first() -> None:
    """``target_motions``: each env draws its motion index from its world generator, then
    its targets as ``initial_targets`` gives them for that motion."""
    from multiseek.rng import spawn
    from multiseek.sim import Simulator

    config = ScenarioConfig(target_motions=("patrol", "constant_velocity"))
    sim = Simulator(config, 16)
    sim.reset(spawn(5, 16))
    assert set(sim.state.motion.tolist()) == {0, 1}  # both motions among 16 episodes
    for b, rng in enumerate(spawn(5, 16)):
        rng.integers(0, 2**62)  # the belief seed the reset draws first
        index = int(rng.integers(2))
        assert index == sim.state.motion[b]
        targets, _ = initial_targets(rng, config, config.target_motions[index])
        np.testing.assert_array_equal(sim.state.targets[b], targets)
        on_edge = np.isclose(targets[0, :2], 10.0) | np.isclose(targets[0, :2], 190.0)
        assert on_edge.any() == (index == 0)  # the patrol starts at a corner of the inner box


def test_a_one_motion_mixture_is_that_motion_bit_for_bit() -> None:
    plain = multiseek.parallel_env(target_motion="zigzag")
    mixed = multiseek.parallel_env(target_motions=("zigzag",))
    for env in (plain, mixed):
        env.reset(seed=11)
    for _ in range(30):
        a = plain.step({"seeker_0": 3})
        b = mixed.step({"seeker_0": 3})
        np.testing.assert_array_equal(a[0]["seeker_0"], b[0]["seeker_0"])
    np.testing.assert_array_equal(plain.simulator.state.targets, mixed.simulator.state.targets)


def test_each_env_of_a_mixture_flies_its_own_motion() -> None:
    """In a batch of zig-zag, fleeing and waypoint targets every env's velocity is its own
    motion's (``motion_velocity`` on that env alone, on a copy of its generator)."""
    import copy

    from multiseek.rng import spawn
    from multiseek.sim import Simulator
    from multiseek.world.dynamics import (
        discrete_velocity,
        motion_velocity,
        scripted_target_velocity,
    )

    config = ScenarioConfig(target_motions=("zigzag", "flee", "waypoints"))
    sim = Simulator(config, 12)
    sim.reset(spawn(2, 12))
    st = sim.state
    assert set(st.motion.tolist()) == {0, 1, 2}
    hold = discrete_velocity(np.full((12, 1), 12))
    for _ in range(40):
        velocity, waypoints = scripted_target_velocity(
            st.targets, st.seekers, st.waypoints, copy.deepcopy(sim.rngs), config, st.motion
        )
        for b in range(12):
            alone, alone_waypoints = motion_velocity(
                config.target_motions[st.motion[b]],
                st.targets[b : b + 1],
                st.seekers[b : b + 1],
                st.waypoints[b : b + 1],
                [copy.deepcopy(sim.rngs[b])],
                config,
            )
            np.testing.assert_array_equal(velocity[b], alone[0])
            np.testing.assert_array_equal(waypoints[b], alone_waypoints[0])
        sim.step(hold)
        st = sim.state


@pytest.mark.parametrize("bad", ["patrol", ("patrol", "orbit"), 3])
def test_a_bad_target_motion_mixture_is_refused_by_name(bad: object) -> None:
    with pytest.raises(ValueError, match="target_motions"):
        ScenarioConfig(target_motions=bad)  # type: ignore[arg-type]
