"""Filter checks (SPEC 3): convergence, entropy, resamplers, the re-initialisation guard."""

from __future__ import annotations

import math
from unittest import mock

import filterpy.monte_carlo.resampling as fp
import numpy as np
import pytest

import multiseek
from multiseek.belief import resampling
from multiseek.belief.particle import ParticleBelief
from multiseek.config import ScenarioConfig
from multiseek.rng import spawn
from multiseek.world.sensors import BearingSensor


def _stationary_error(seed: int, seekers: list[list[float]], steps: int, circle: bool) -> float:
    env = multiseek.parallel_env(
        n_seekers=len(seekers), target_motion="stationary", action_mode="continuous"
    )
    env.reset(seed=seed, options={"seekers": seekers, "targets": [[100, 100, 0, 0]]})
    info = {}
    for _ in range(steps):
        actions = {}
        for i, a in enumerate(env.agents):
            if circle:  # fly tangentially around the true target at 30 m (a test rig)
                n, e, _ = env.simulator.state.seekers[0, i]
                r = np.array([n - 100, e - 100])
                d = np.linalg.norm(r)
                u = np.array([-r[1], r[0]]) / d - 2.0 * (d - 30) / 30 * r / d
                actions[a] = (u / max(np.linalg.norm(u), 1)).astype(np.float32)
            else:
                actions[a] = np.zeros(2, np.float32)
        _, _, _, _, info = env.step(actions)
    return info["seeker_0"]["tracking_error"]


def test_two_seekers_at_right_angles_localise_in_10_steps() -> None:
    errors = [
        _stationary_error(s, [[60, 100, 0.0], [100, 60, 0.0]], 10, circle=False) for s in range(7)
    ]
    assert np.median(errors) < 5.0


def test_circling_seeker_localises_within_50_steps() -> None:
    errors = [_stationary_error(s, [[130, 100, 0.0]], 50, circle=True) for s in range(5)]
    assert np.median(errors) < 5.0


def test_uniform_prior_entropy_near_log_n_and_falls() -> None:
    env = multiseek.parallel_env()
    _, infos = env.reset(seed=0)
    h0 = infos["seeker_0"]["entropy"]
    assert h0 == pytest.approx(math.log(2000), abs=0.6)
    assert h0 <= math.log(2000)
    hs = []
    for k in range(40):
        _, _, _, _, infos = env.step({"seeker_0": k % 12})
        hs.append(infos["seeker_0"]["entropy"])
    assert np.mean(hs[-10:]) < h0 - 2.0


@pytest.mark.parametrize("name", ["stratified", "systematic", "multinomial", "residual"])
def test_resampler_expected_counts(name: str) -> None:
    """Each particle is drawn N * w_i times on average (unbiasedness), over many rows."""
    rng = np.random.default_rng(1)
    n, rows = 50, 4000
    w = rng.random(n) ** 2
    w /= w.sum()
    weights = np.broadcast_to(w, (rows, n)).copy()
    idx = resampling.RESAMPLERS[name](weights, rng)
    assert idx.shape == (rows, n) and idx.min() >= 0 and idx.max() < n
    counts = np.stack([np.bincount(r, minlength=n) for r in idx])
    assert np.all(counts.sum(axis=1) == n)
    mean = counts.mean(axis=0)
    se = counts.std(axis=0) / math.sqrt(rows) + 1e-3
    assert np.all(np.abs(mean - n * w) < 5 * se + 1e-9)
    # the low-variance schemes bound each count: systematic within 1 of N w_i, stratified
    # within 2, residual at least floor(N w_i)
    if name == "systematic":
        assert np.all(np.abs(counts - n * w) < 1.0 + 1e-9)
    elif name == "stratified":
        assert np.all(np.abs(counts - n * w) < 2.0 + 1e-9)
    elif name == "residual":
        assert np.all(counts >= np.floor(n * w))


def _fake_random(u: np.ndarray, scalar: bool):
    """A stand-in for ``numpy.random.random`` returning the given uniforms."""

    def fake(size=None):
        return u[0] if scalar else u[:size]

    return fake


@pytest.mark.parametrize(
    ("name", "ref", "draws"),
    [
        ("stratified", fp.stratified_resample, "n"),
        ("systematic", fp.systematic_resample, "one"),
        ("multinomial", fp.multinomial_resample, "n"),
    ],
)
def test_resampler_matches_filterpy_for_same_uniforms(name: str, ref, draws: str) -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        n = int(rng.integers(2, 300))
        w = rng.random(n) ** 3
        w /= w.sum()
        u = rng.random(n) if draws == "n" else rng.random(1)
        fake = _fake_random(u, draws == "one")
        with mock.patch.object(fp, "random", fake):
            expected = ref(w)
        got = getattr(resampling, f"{name}_from_uniforms")(w[None], u[None])[0]
        np.testing.assert_array_equal(got, expected)


def test_residual_resampler_is_liu_chen() -> None:
    """filterpy's residual_resample normalises ``w - floor(N w)`` (not ``N w - floor(N w)``),
    so ours is checked against the definition instead: the deterministic copies first."""
    w = np.array([0.5, 0.3, 0.15, 0.05])
    idx = resampling.residual_from_uniforms(w[None], np.array([[0.1, 0.9, 0.5, 0.2]]))[0]
    counts = np.bincount(idx, minlength=4)
    assert np.all(counts >= np.floor(4 * w))
    np.testing.assert_array_equal(idx[:3], [0, 0, 1])


def test_resamplers_use_only_the_given_generator() -> None:
    w = np.full((2, 100), 0.01)
    legacy = np.random.mtrand._rand  # the global legacy state must stay untouched
    for name, fn in resampling.RESAMPLERS.items():
        before = legacy.get_state()[1].copy()
        a = fn(w, spawn(7, 2))
        b = fn(w, spawn(7, 2))
        np.testing.assert_array_equal(a, b, err_msg=name)
        np.testing.assert_array_equal(legacy.get_state()[1], before)


@pytest.mark.parametrize("particle_filter", ["bootstrap", "regularised", "rao_blackwellised"])
def test_impossible_measurement_reinitialises_without_nan(particle_filter: str) -> None:
    """The bootstrap filter re-draws at the first impossible reading, the regularised and the
    Rao-Blackwellised ones after ``reset_after`` in a row; a NaN reading (not taken) is
    skipped: no re-draw, the weights unchanged."""
    cfg = ScenarioConfig(particle_filter=particle_filter)
    belief = ParticleBelief(cfg, 1)
    rngs = spawn(0, 1)
    belief.initialize(rngs)
    # squeeze the belief to a point due north of the seeker
    belief.state[0] = 150.0
    belief.state[1] = 100.0
    belief.state[2:] = 0.0
    seekers = np.array([[[100.0, 100.0, 0.0]]])
    sensor = BearingSensor(cfg.bearing_sigma)
    z = np.array([[[math.pi]]])  # a reading due south: impossible under every particle
    for _ in range(1 if particle_filter == "bootstrap" else cfg.reset_after - 1):
        flags = belief.update(rngs, z, seekers, sensor)
        belief.resample(rngs)
        if particle_filter != "bootstrap":
            assert not flags[0, 0]  # inconsistent, not yet re-drawn
    if particle_filter != "bootstrap":
        flags = belief.update(rngs, z, seekers, sensor)
        belief.resample(rngs)
    assert flags[0, 0]
    assert np.all(np.isfinite(belief.particles)) and np.all(np.isfinite(belief.weights))
    assert belief.estimate()[0, 0, 0] < 100  # the new belief lies south of the seeker
    before = belief.state.copy()
    nan_flags = belief.update(rngs, np.array([[[np.nan]]]), seekers, sensor)
    assert not nan_flags[0, 0] and np.all(np.isfinite(belief.weights))
    np.testing.assert_array_equal(belief.state, before)
    np.testing.assert_allclose(belief.weights, 1.0 / cfg.n_particles)


@pytest.mark.parametrize("particle_filter", ["bootstrap", "regularised", "rao_blackwellised"])
def test_filter_reset_reported_in_infos(particle_filter: str) -> None:
    env = multiseek.parallel_env(target_motion="stationary", particle_filter=particle_filter)
    env.reset(seed=0)
    sim = env.simulator
    sim.state.targets[0, 0] = [20.0, 100.0, 0.0, 0.0]
    steps = 1 if particle_filter == "bootstrap" else sim.config.reset_after
    for k in range(steps):
        sim.belief.state[0] = 150.0  # belief north of the seeker, target placed south
        sim.belief.state[1] = 100.0
        _, _, _, _, infos = env.step({"seeker_0": 12})
        assert infos["seeker_0"]["filter_reset"] is (k == steps - 1)
    assert np.all(np.isfinite(infos["seeker_0"]["estimate"]))


def test_ess_threshold_skips_resampling_when_weights_are_even() -> None:
    cfg = ScenarioConfig(resample_ess=0.5)
    belief = ParticleBelief(cfg, 1)
    rngs = spawn(0, 1)
    belief.initialize(rngs)
    before = belief.state.copy()
    belief.weights[:] = 1.0 / cfg.n_particles
    belief.uniform_weights = False
    belief.resample(rngs)
    np.testing.assert_array_equal(belief.state, before)
