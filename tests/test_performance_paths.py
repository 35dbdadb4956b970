"""The fast paths keep the semantics: determinism, B = 1 vs B = K equivalence bit for bit,
chunking and threads invisible, the fused step equal to the separate calls, fast normals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import multiseek
from multiseek.belief import particle, resampling
from multiseek.belief.particle import ParticleBelief
from multiseek.config import ScenarioConfig
from multiseek.rng import spawn, standard_normal_f32
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity
from multiseek.world.sensors import make_sensor

CONFIGS = [
    {},
    {"n_seekers": 2, "n_targets": 2, "target_motion": "flee"},
    {"n_particles": 333, "target_motion": "waypoints", "resampler": "systematic"},
    {"sensor": "fov", "resampler": "multinomial", "motion_model": "manoeuvre"},
    {"resampler": "residual", "resample_ess": 0.5, "target_motion": "constant_velocity"},
]


def _snapshot(sim: Simulator, b: int) -> dict[str, np.ndarray]:
    return {
        "seekers": sim.state.seekers[b].copy(),
        "targets": sim.state.targets[b].copy(),
        "particles": sim.belief.particles[b].copy(),
        "weights": np.broadcast_to(sim.belief.weights[b], sim.belief.particles.shape[1:3]).copy(),
        "estimate": sim.belief.estimate()[b].copy(),
        "entropy": sim.entropy[b].copy(),
        "collision": sim.collision[b].copy(),
        "reward": sim.seeker_reward[b].copy(),
        "z": sim.measurements[b].copy(),
        "flags": sim.belief.reset_flags[b].copy(),
    }


def _run(config: ScenarioConfig, seeds: list[int], actions: np.ndarray, batch: int) -> list:
    """Per-step snapshots of the envs with ``seeds`` stepped at batch size ``batch``."""
    out: list[list[dict]] = [[] for _ in seeds]
    for lo in range(0, len(seeds), batch):
        ids = list(range(lo, min(lo + batch, len(seeds))))
        sim = Simulator(config, len(ids))
        sim.reset([np.random.default_rng(seeds[i]) for i in ids])
        for k in range(actions.shape[0]):
            sim.step(discrete_velocity(actions[k, ids]))
            for j, i in enumerate(ids):
                out[i].append(_snapshot(sim, j))
    return out


def _assert_same(a: list, b: list) -> None:
    for env_a, env_b in zip(a, b, strict=True):
        for step, (sa, sb) in enumerate(zip(env_a, env_b, strict=True)):
            for key in sa:
                np.testing.assert_array_equal(sa[key], sb[key], err_msg=f"{key} at step {step}")


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_batched_core_equals_single_envs_bit_for_bit(kwargs: dict, monkeypatch) -> None:
    """Env ``i`` of a batch (several chunks, on threads) gives exactly what a B = 1 env with
    the same seed gives."""
    monkeypatch.setattr(particle, "CHUNK_PARTICLES", 2 * 2000)  # chunks of a few envs
    config = ScenarioConfig(max_steps=30, **kwargs)
    seeds = [11 + 7 * i for i in range(7)]
    actions = np.random.default_rng(0).integers(0, 13, size=(20, 7, config.n_seekers))
    single = _run(config, seeds, actions, batch=1)
    particle.set_num_threads(2)
    batched = _run(config, seeds, actions, batch=7)
    _assert_same(single, batched)


def test_threads_do_not_change_results(monkeypatch) -> None:
    monkeypatch.setattr(particle, "CHUNK_PARTICLES", 2000)
    config = ScenarioConfig(max_steps=20)
    seeds = list(range(6))
    actions = np.random.default_rng(1).integers(0, 13, size=(15, 6, 1))
    try:
        particle.set_num_threads(1)
        one = _run(config, seeds, actions, batch=6)
        particle.set_num_threads(2)
        two = _run(config, seeds, actions, batch=6)
    finally:
        particle.set_num_threads(2)
    _assert_same(one, two)


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_fused_advance_equals_separate_calls(kwargs: dict) -> None:
    config = ScenarioConfig(**kwargs)
    sensor = make_sensor(config)
    rng = np.random.default_rng(3)
    beliefs = [ParticleBelief(config, 3), ParticleBelief(config, 3)]
    streams = [spawn(5, 3), spawn(5, 3)]
    for belief, rngs in zip(beliefs, streams, strict=True):
        belief.initialize(rngs)
    s = config.n_seekers
    for _ in range(10):
        seekers = np.concatenate(
            [rng.uniform(0, 200, (3, s, 2)), rng.uniform(0, 2 * math.pi, (3, s, 1))], axis=-1
        )
        z = rng.uniform(0, 2 * math.pi, (3, s, config.n_targets))
        if config.sensor == "fov":
            z = (z > math.pi).astype(float)
        fused, separate = beliefs
        mass = fused.advance(streams[0], config.dt, z, seekers, sensor, config.safe_distance)
        separate.predict(streams[1], config.dt)
        separate.update(streams[1], z, seekers, sensor)
        separate.resample(streams[1])
        np.testing.assert_array_equal(fused.state, separate.state)
        np.testing.assert_array_equal(fused.weights, separate.weights)
        np.testing.assert_array_equal(fused.reset_flags, separate.reset_flags)
        np.testing.assert_array_equal(fused.estimate(), separate.estimate())
        np.testing.assert_array_equal(fused.entropy(), separate.entropy())
        np.testing.assert_array_equal(mass, separate.mass_within(seekers, config.safe_distance))


def test_pettingzoo_env_equals_batched_core() -> None:
    """The PettingZoo face at B = 1 is the batched core's env ``b`` for the same seed."""
    seeds = [3, 4, 5]
    actions = np.random.default_rng(2).integers(0, 13, size=(100, 3))
    sim = Simulator(ScenarioConfig(), 3)
    sim.reset([np.random.default_rng(s) for s in seeds])
    envs = [multiseek.parallel_env() for _ in seeds]
    for env, seed in zip(envs, seeds, strict=True):
        env.reset(seed=seed)
    for k in range(100):
        result = sim.step(discrete_velocity(actions[k][:, None]))
        for b, env in enumerate(envs):
            _, rewards, _, truncs, infos = env.step({"seeker_0": int(actions[k, b])})
            assert rewards["seeker_0"] == result.seeker_rewards[b, 0]
            np.testing.assert_array_equal(infos["seeker_0"]["estimate"], sim.belief.estimate()[b])
            assert infos["seeker_0"]["entropy"] == sim.entropy[b].mean()
            assert truncs["seeker_0"] == bool(result.truncated[b])


def test_fast_normals_are_standard_normal_and_deterministic() -> None:
    x = standard_normal_f32(spawn(0, 2), (100001,))
    assert x.dtype == np.float32 and x.shape == (2, 100001)
    np.testing.assert_array_equal(x, standard_normal_f32(spawn(0, 2), (100001,)))
    assert not np.array_equal(x[0], x[1])
    for row in x.astype(np.float64):
        assert np.all(np.isfinite(row))
        assert abs(row.mean()) < 0.02 and abs(row.var() - 1) < 0.02
        assert stats.kstest(row, "norm").pvalue > 1e-3
    # the two halves of a row (cos and sin of the same pairs) are uncorrelated
    half = x.shape[1] // 2
    assert abs(np.corrcoef(x[0, :half], x[0, half : 2 * half])[0, 1]) < 0.02


def test_indices_from_below_repeat_each_particle_by_its_count() -> None:
    rng = np.random.default_rng(4)
    for rows, n in [(r, n) for r in (1, 5) for n in (1, 2, 7, 100)]:
        w = rng.random((rows, n)) ** 4
        w /= w.sum(axis=-1, keepdims=True)
        counts = np.stack([rng.multinomial(n, row) for row in w])
        below = np.cumsum(counts, axis=-1)
        idx = resampling.indices_from_below(below)
        expected = np.stack([np.repeat(np.arange(n), c) for c in counts])
        np.testing.assert_array_equal(idx, expected)


@pytest.mark.parametrize("kernels_on", [True, False])
def test_rich_observations_spread_from_the_chunks_is_ndarray_var(
    kernels_on: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With ``obs_mode="rich"`` the spread is computed in ``advance``'s chunks: bit for bit
    the standard deviation ``ndarray.var`` gives over the whole batch, with uneven chunks,
    the compiled kernels on and off; the other observation modes compute it on demand."""
    from multiseek.sim import Simulator
    from multiseek.world.dynamics import discrete_velocity

    if kernels_on and not particle.kernels.enabled():
        pytest.skip("numba is not installed")
    if not kernels_on:
        monkeypatch.setattr(particle.kernels, "enabled", lambda: False)
    sim = Simulator(ScenarioConfig(obs_mode="rich", n_particles=300, n_seekers=2), 9)
    assert sim.belief.eager_spread
    sim.belief._spans = [(0, 2), (2, 7), (7, 9)]
    sim.reset(spawn(0, 9))
    rng = np.random.default_rng(0)
    for _ in range(4):
        sim.step(discrete_velocity(rng.integers(0, 13, size=(9, 2))))
        state = sim.belief.state
        expected = np.sqrt(state[:2].var(axis=-1, dtype=np.float64)).transpose(1, 2, 0)
        assert "spread" in sim.belief._cached  # from the chunks, before any call
        np.testing.assert_array_equal(sim.belief.spread(), expected)
    assert not Simulator(ScenarioConfig(obs_mode="paper"), 2).belief.eager_spread
