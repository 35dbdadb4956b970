"""The torch backend (``backend="torch"``, CPU here): each torch kernel against its numpy twin
on the same inputs, the same prior as numpy for the same seed, determinism, the PettingZoo API,
and the two backends against each other in distribution on the same worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

torch = pytest.importorskip("torch")

import multiseek  # noqa: E402
from multiseek.belief import grid, resampling  # noqa: E402
from multiseek.belief import torch_particle as tp  # noqa: E402
from multiseek.belief.grid import mass_within  # noqa: E402
from multiseek.config import ScenarioConfig  # noqa: E402
from multiseek.rng import spawn  # noqa: E402
from multiseek.sim import Simulator  # noqa: E402
from multiseek.world.dynamics import discrete_velocity  # noqa: E402
from multiseek.world.sensors import BearingSensor, FovSensor  # noqa: E402


def _particles(rng: np.random.Generator, b: int, t: int, n: int) -> np.ndarray:
    p = np.empty((b, t, n, 4), dtype=np.float32)
    p[..., :2] = rng.uniform(0, 200, size=(b, t, n, 2))
    p[..., 2:] = rng.uniform(-2, 2, size=(b, t, n, 2))
    return p


def _seekers(rng: np.random.Generator, b: int, s: int) -> np.ndarray:
    out = np.empty((b, s, 3))
    out[..., :2] = rng.uniform(0, 200, size=(b, s, 2))
    out[..., 2] = rng.uniform(0, 2 * np.pi, size=(b, s))
    return out


def _torch_log_likelihood(sensor, z: np.ndarray, seekers: np.ndarray, particles: np.ndarray):
    """The sensor's torch likelihood on the numpy inputs of its numpy twin."""
    return sensor.log_likelihood_torch(
        torch.as_tensor(z),
        torch.as_tensor(seekers),
        torch.as_tensor(particles[..., 0]),
        torch.as_tensor(particles[..., 1]),
    )


# ------------------------------------------------------------------ config
@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"backend": "torch", "belief": "ekf"}, "backend"),
        ({"backend": "torch", "resampler": "residual"}, "resampler"),
        ({"backend": "torch", "device": "tpu"}, "device"),
        ({"backend": "torch", "device": "nonsense:x"}, "device"),
        ({"backend": "numpy", "device": "cuda"}, "device"),
    ],
)
def test_bad_backend_combinations_are_named(changes: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        ScenarioConfig(**changes)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the no-CUDA message")
def test_cuda_without_a_device_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="device"):
        ScenarioConfig(backend="torch", device="cuda")


# ------------------------------------------------------------------ kernels
@pytest.mark.parametrize("n_seekers", [1, 3])
def test_bearing_likelihood_matches_numpy(n_seekers: int) -> None:
    rng = np.random.default_rng(0)
    b, t, n = 3, 2, 500
    particles = _particles(rng, b, t, n)
    seekers = _seekers(rng, b, n_seekers)
    z = rng.uniform(0, 2 * np.pi, size=(b, n_seekers, t))
    sensor = BearingSensor(math.radians(5.0))
    expected = sensor.log_likelihood(z, seekers, particles)
    got = _torch_log_likelihood(sensor, z, seekers, particles)
    assert got.dtype == torch.float32 and got.shape == (b, t, n)
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-4, atol=1e-2)


def test_fov_likelihood_matches_numpy() -> None:
    rng = np.random.default_rng(1)
    b, s, t, n = 2, 2, 2, 400
    particles = _particles(rng, b, t, n)
    seekers = _seekers(rng, b, s)
    z = rng.integers(0, 2, size=(b, s, t)).astype(np.float64)
    sensor = FovSensor(math.radians(120.0), 0.1)
    expected = sensor.log_likelihood(z, seekers, particles)
    got = _torch_log_likelihood(sensor, z, seekers, particles)
    # a particle within float32 rounding of a cone edge may fall on the other side
    agree = np.isclose(got.numpy(), expected, atol=1e-6)
    assert agree.mean() > 0.999


@pytest.mark.parametrize("resampler", ["stratified", "systematic", "multinomial"])
def test_resampling_indices_match_numpy_for_the_same_uniforms(resampler: str) -> None:
    rng = np.random.default_rng(2)
    w = rng.dirichlet(np.full(300, 0.3), size=(4, 2))
    w[0, 0] = 0.0
    w[0, 0, 17] = 1.0  # one particle holds all the mass
    per_row = 1 if resampler == "systematic" else 300
    u = rng.random((4, 2, per_row))
    expected = getattr(resampling, f"{resampler}_from_uniforms")(w, u)
    cum = torch.as_tensor(resampling.cumulative(w))
    got = tp.resample_indices(resampler, cum, torch.as_tensor(u))
    np.testing.assert_array_equal(got.numpy(), expected)


def test_grid_entropy_and_mass_match_numpy() -> None:
    rng = np.random.default_rng(3)
    b, t, n, bins = 3, 2, 700, 50
    particles = _particles(rng, b, t, n)
    particles[0, 0, :, :2] = 37.0  # all in one bin: entropy 0
    particles[1, 0, :5, 0] = 200.0  # on the far wall
    table = torch.tensor(grid.count_log_count(n))
    offsets = torch.arange(0, b * t * bins * bins, bins * bins).view(b, t, 1)
    got = tp.grid_entropy(
        torch.as_tensor(particles[..., 0]),
        torch.as_tensor(particles[..., 1]),
        200.0,
        bins,
        table,
        offsets,
    )
    np.testing.assert_allclose(got.numpy(), grid.entropy(particles, None, 200.0, bins), atol=1e-12)
    assert abs(float(got[0, 0])) < 1e-12
    points = _seekers(rng, b, 2)
    state = np.ascontiguousarray(particles.transpose(3, 0, 1, 2))
    mass = tp.mass_within(
        torch.as_tensor(state[0]), torch.as_tensor(state[1]), torch.as_tensor(points), 40.0
    )
    np.testing.assert_array_equal(mass.numpy(), mass_within(state, None, points, 40.0))


# ------------------------------------------------------------------ the belief
def test_reset_draws_the_numpy_backends_prior() -> None:
    sims = {
        name: Simulator(ScenarioConfig(backend=name, n_targets=2, n_particles=300), 3)
        for name in ("numpy", "torch")
    }
    for sim in sims.values():
        sim.reset(spawn(11, 3))
    np.testing.assert_array_equal(sims["torch"].belief.particles, sims["numpy"].belief.particles)
    np.testing.assert_allclose(sims["torch"].entropy, sims["numpy"].entropy)


def _trajectory(config: ScenarioConfig, batch: int, seed: int, steps: int) -> list[np.ndarray]:
    sim = Simulator(config, batch)
    sim.reset(spawn(seed, batch))
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        sim.step(discrete_velocity(rng.integers(0, 13, size=(batch, config.n_seekers))))
        out += [sim.belief.particles.copy(), sim.entropy.copy(), sim.collision.copy()]
    return out


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"resampler": "systematic", "n_seekers": 2, "n_targets": 2},
        {"resampler": "multinomial", "sensor": "fov", "motion_model": "manoeuvre"},
        {"resample_ess": 0.5},
    ],
)
def test_same_seed_same_episode_and_no_nan(changes: dict) -> None:
    config = ScenarioConfig(backend="torch", n_particles=400, **changes)
    first = _trajectory(config, 4, 5, 30)
    second = _trajectory(config, 4, 5, 30)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
        assert np.all(np.isfinite(a))
    particles = first[-3]
    assert particles[..., :2].min() >= 0 and particles[..., :2].max() <= config.area_size
    assert np.abs(particles[..., 2:]).max() <= config.prior_velocity
    other = _trajectory(config, 4, 6, 30)
    assert not np.array_equal(first[-3], other[-3])


def test_fused_step_and_separate_calls_keep_the_weights_normalised() -> None:
    config = ScenarioConfig(backend="torch", n_particles=500)
    sim = Simulator(config, 2)
    sim.reset(spawn(0, 2))
    belief, sensor = sim.belief, sim.sensor
    z = sensor.sample(sim.rngs, sim.state.seekers, sim.state.targets)
    belief.predict(sim.belief_rngs, 1.0)
    belief.update(sim.belief_rngs, z, sim.state.seekers, sensor)
    w = belief.weights
    np.testing.assert_allclose(w.sum(axis=-1), 1.0)
    assert not np.allclose(w, 1.0 / 500)
    entropy_weighted = belief.entropy()
    belief.resample(sim.belief_rngs)
    np.testing.assert_allclose(belief.weights, 1.0 / 500)
    assert abs(belief.entropy() - entropy_weighted).max() < 0.5


@pytest.mark.parametrize("particle_filter", ["bootstrap", "regularised", "rao_blackwellised"])
def test_impossible_reading_reinitialises_like_numpy(particle_filter: str) -> None:
    """The bootstrap filter re-draws at the first impossible reading, the regularised and the
    Rao-Blackwellised ones after ``reset_after`` of them in a row, as the numpy backend does."""
    config = ScenarioConfig(backend="torch", n_particles=300, particle_filter=particle_filter)
    sim = Simulator(config, 2)
    sim.reset(spawn(0, 2))
    belief = sim.belief
    belief.state[:, 0, 0, :] = 0.0  # every particle of env 0 at the origin ...
    belief.state[:2, 0, 0, :] = 1.0
    seekers = np.array([[[100.0, 100.0, 0.0]], [[100.0, 100.0, 0.0]]])
    z = np.array([[[math.pi / 4]], [[0.3]]])  # ... but the reading points away from it
    calls = 1 if particle_filter == "bootstrap" else config.reset_after
    for k in range(calls):
        flags = belief.update(sim.belief_rngs, z, seekers, sim.sensor)
        assert flags.tolist() == ([[True], [False]] if k == calls - 1 else [[False], [False]])
    assert belief.particles[0, 0, :, :2].std() > 30  # drawn again from the prior
    np.testing.assert_allclose(belief.weights.sum(axis=-1), 1.0)


def test_parallel_api_and_seeded_env_on_torch() -> None:
    from pettingzoo.test import parallel_api_test

    env = multiseek.parallel_env(backend="torch", n_particles=300, max_steps=20)
    parallel_api_test(env, num_cycles=50)
    obs = []
    for _ in range(2):
        o, _ = env.reset(seed=3)
        run = [o["seeker_0"]]
        while env.agents:
            o, *_ = env.step({"seeker_0": 4})
            if o:
                run.append(o["seeker_0"])
        obs.append(np.array(run))
    np.testing.assert_array_equal(obs[0], obs[1])


def test_vector_env_on_torch() -> None:
    """The SB3 vector env on torch flies the numpy backend's worlds: the same seed and actions
    give the same seekers, targets and readings at every step (only the filters' noise
    differs), and every env is truncated at ``max_steps``, not before, then starts again."""
    from multiseek.vector import SeekerVecEnv

    steps, batch = 5, 3
    actions = np.random.default_rng(2).integers(0, 13, size=(steps + 1, batch))
    worlds = {}
    for backend in ("numpy", "torch"):
        config = ScenarioConfig(backend=backend, n_particles=200, max_steps=steps)
        venv = SeekerVecEnv(batch, config=config)
        venv.seed(0)
        obs = venv.reset()
        sim = venv.simulator
        world = [(sim.state.seekers.copy(), sim.state.targets.copy())]
        for k in range(steps + 1):
            obs, _, done, infos = venv.step(actions[k])
            assert np.all(np.isfinite(obs))
            truncated = k + 1 == steps
            assert done.tolist() == [truncated] * batch, (k, done)
            assert [i["TimeLimit.truncated"] for i in infos] == [truncated] * batch
            if not truncated:  # after the last step the envs have started again
                world.append(
                    (sim.state.seekers.copy(), sim.state.targets.copy(), sim.measurements.copy())
                )
        assert sim.state.step.tolist() == [1] * batch  # one step into the next episode
        worlds[backend] = world
    assert len(worlds["torch"]) == steps + 1
    for a, b in zip(worlds["numpy"], worlds["torch"], strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    assert np.all(np.isfinite(worlds["torch"][1][2]))  # the readings are real bearings


# --------------------------------------------------- the same in distribution
def test_backends_agree_in_distribution_on_the_same_worlds() -> None:
    """64 worlds (seeds 0..63), the same scripted seeker moves: the world, and so every reading,
    is the same under both backends, only the filters' noise differs. Per-world entropy and
    tracking error at steps 30..60 agree in distribution (KS and paired means)."""
    batch, steps = 64, 60
    actions = np.random.default_rng(9).integers(0, 13, size=(steps, batch, 1))
    figures = {}
    for name in ("numpy", "torch"):
        sim = Simulator(ScenarioConfig(backend=name), batch)
        sim.reset(spawn(0, batch))
        entropy, error = [], []
        for k in range(steps):
            sim.step(discrete_velocity(actions[k]))
            if k >= 30:
                entropy.append(sim.entropy[:, 0].copy())
                error.append(sim.tracking_error[:, 0].copy())
        figures[name] = (np.mean(entropy, axis=0), np.mean(error, axis=0), sim.state.targets.copy())
    np.testing.assert_array_equal(figures["numpy"][2], figures["torch"][2])  # the same worlds
    for k in (0, 1):
        a, b = figures["numpy"][k], figures["torch"][k]
        assert stats.ks_2samp(a, b).pvalue > 1e-3
        diff = a - b
        assert abs(diff.mean()) < 4 * diff.std(ddof=1) / math.sqrt(batch) + 1e-9


@pytest.mark.parametrize("obs_mode", ["paper", "rich", "grid"])
def test_gymnasium_checker_and_render_on_torch(obs_mode: str) -> None:
    from gymnasium.utils.env_checker import check_env

    from multiseek.wrappers import SeekerEnv

    config = ScenarioConfig(backend="torch", obs_mode=obs_mode, n_particles=300, max_steps=10)
    env = SeekerEnv(config=config, render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    obs, _ = env.reset(seed=1)
    for _ in range(3):
        obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    frame = env.render()
    assert frame is not None and frame.ndim == 3 and frame.shape[2] == 3


def test_a_missing_reading_is_skipped_on_torch_too() -> None:
    """The torch belief weighs by the finite readings alone, as the numpy one does: the same
    log-likelihood as a filter of the other seekers, no reset, and none when nobody reads."""
    sensor = BearingSensor(math.radians(5.0))
    config = ScenarioConfig(n_seekers=2, backend="torch")
    seekers = np.array([[[20.0, 30.0, 0.0], [150.0, 60.0, 1.0]]])
    target = np.array([[[100.0, 120.0, 1.0, 0.0]]])
    belief = tp.TorchParticleBelief(config, 1)
    belief.initialize([np.random.default_rng(3)])
    rngs, noise = [np.random.default_rng(4)], np.random.default_rng(5)
    for _ in range(10):
        belief.advance(rngs, 1.0, sensor.sample(noise, seekers, target), seekers, sensor, 15.0)
    z = sensor.sample(noise, seekers, target)
    north, east = belief._t[0], belief._t[1]
    alone, gate_one = belief._readings_log_likelihood_torch(
        sensor, torch.as_tensor(z[:, 1:]), torch.as_tensor(seekers[:, 1:]), north, east
    )
    z[0, 0, 0] = np.nan
    masked, gate = belief._readings_log_likelihood_torch(
        sensor, torch.as_tensor(z), torch.as_tensor(seekers), north, east
    )
    assert torch.equal(masked, alone) and float(gate) == gate_one
    before = belief.estimate().copy()
    belief.advance(rngs, 1.0, z, seekers, sensor, 15.0)
    assert not belief.reset_flags.any()
    assert np.hypot(*(belief.estimate() - before)[0, 0, :2]) < 5.0
    z[:] = np.nan
    belief.advance(rngs, 1.0, z, seekers, sensor, 15.0)
    assert not belief.reset_flags.any()
