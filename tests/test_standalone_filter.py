"""The standalone ``ParticleFilter``: its lazy ``predict`` runs with the next ``update`` in the
belief's one-pass ``advance``, with the same numbers as the three separate calls, for any
number of seekers (the kernels' bearing buffers follow the readings, not ``n_seekers``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from multiseek.belief import kernels
from multiseek.belief.filters import ParticleFilter
from multiseek.belief.particle import ParticleBelief
from multiseek.config import ScenarioConfig
from multiseek.world.sensors import BearingSensor

POSES = np.array([[100.0, 100.0, 0.3], [50.0, 150.0, 1.0], [160.0, 40.0, 2.0]])


class SeparateCalls(ParticleFilter):
    """The filter as it was before the lazy predict: predict carried out at once, so that
    ``update`` runs the belief's separate ``update`` and ``resample``."""

    def predict(self, dt: float = 1.0) -> None:
        self._belief.predict([self.rng], dt)


def _readings(steps: int, n_seekers: int, seed: int) -> list[np.ndarray]:
    """Noisy bearings (radians, relative to each seeker's heading) of a target crossing the
    area, from the first ``n_seekers`` of ``POSES``; step 20's are turned by 180 degrees."""
    sensor = BearingSensor(math.radians(3.0))
    rng = np.random.default_rng(seed)
    poses = POSES[None, :n_seekers]
    out = []
    for k in range(steps):
        truth = np.array([[[60.0 + 0.7 * k, 80.0 + 0.3 * k, 0.7, 0.3]]])
        z = sensor.readings_from_noise(poses, truth, rng.standard_normal((1, n_seekers, 1)))
        if k == 20:
            z = np.mod(z + math.pi, 2 * math.pi)
        out.append(z[0, :, 0])
    return out


def _run(f: ParticleFilter, readings: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Every step's estimate, covariance and entropy, and the last step's particles."""
    rows = []
    for z in readings:
        f.predict(1.0)
        f.update(z, POSES[: len(z)])
        rows.append(np.concatenate([f.estimate, f.cov.ravel(), [f.entropy()], [f.resets]]))
    return np.array(rows), f.particles


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("particle_filter", ["rao_blackwellised", "regularised", "bootstrap"])
@pytest.mark.parametrize("n_seekers", [1, 2, 3])
def test_lazy_predict_gives_the_separate_calls_numbers(
    compiled: bool, particle_filter: str, n_seekers: int
) -> None:
    """40 steps of readings from 1-3 seekers (the config has one) give bit for bit the same
    estimates, covariances, entropies, resets and particles with predict fused into the
    update as with the three separate calls, on the numpy path and the compiled one."""
    if compiled and not kernels.available():
        pytest.skip("numba not installed")
    before = kernels.enabled()
    try:
        kernels.set_enabled(compiled)
        config = ScenarioConfig(particle_filter=particle_filter, n_particles=500)
        readings = _readings(40, n_seekers, seed=n_seekers)
        fused, fused_particles = _run(ParticleFilter(config=config, seed=7), readings)
        separate, separate_particles = _run(SeparateCalls(config=config, seed=7), readings)
    finally:
        kernels.set_enabled(before)
    assert np.isfinite(fused).all()
    assert np.array_equal(fused, separate)
    assert np.array_equal(fused_particles, separate_particles)


def test_lazy_predict_with_the_fov_sensor_gives_the_separate_calls_numbers() -> None:
    """The same with the field-of-view antenna (readings 0 or 1), whose likelihood the
    one-pass step weighs through the sensor rather than the bearing kernels."""
    config = ScenarioConfig(sensor="fov", n_particles=500)
    lazy, eager = ParticleFilter(config=config, seed=2), SeparateCalls(config=config, seed=2)
    rng = np.random.default_rng(0)
    for _ in range(30):
        z = rng.integers(0, 2, size=2).astype(float)
        for f in (lazy, eager):
            f.predict(1.0)
            f.update(z, POSES[:2])
        assert np.array_equal(lazy.estimate, eager.estimate)
    assert np.array_equal(lazy.particles, eager.particles)


def test_reading_the_belief_between_predict_and_update_sees_the_prediction() -> None:
    """``estimate`` after ``predict`` is the predicted belief's (the pending predict runs
    then), and the update after it, or after two predicts in a row, is the separate calls'."""
    config = ScenarioConfig(n_particles=500)
    readings = _readings(6, 2, seed=0)
    lazy, eager = ParticleFilter(config=config, seed=3), SeparateCalls(config=config, seed=3)
    for k, z in enumerate(readings):
        for f in (lazy, eager):
            f.predict(1.0)
            if k == 3:
                f.predict(0.5)
        assert np.array_equal(lazy.estimate, eager.estimate)  # the prediction, before the update
        for f in (lazy, eager):
            f.update(z, POSES[:2])
        assert np.array_equal(lazy.particles, eager.particles)
    assert np.array_equal(lazy.belief.weights, eager.belief.weights)


def test_a_bad_dt_leaves_no_predict_pending() -> None:
    """``predict(dt)`` with a bad ``dt`` raises a ValueError naming it, and the filter goes on
    as if it had not been called."""
    config = ScenarioConfig(n_particles=300)
    f, reference = ParticleFilter(config=config, seed=1), ParticleFilter(config=config, seed=1)
    with pytest.raises(ValueError, match="dt"):
        f.predict(-1.0)
    z = _readings(1, 1, seed=2)[0]
    for g in (f, reference):
        g.predict(1.0)
        g.update(z, POSES[:1])
    assert np.array_equal(f.particles, reference.particles)


def test_advance_with_more_seekers_than_the_config_matches_the_separate_calls() -> None:
    """``ParticleBelief.advance`` given readings of 3 seekers on a one-seeker config (the
    kernels' offset buffers sized by the readings): the separate calls' particles and mass."""
    config = ScenarioConfig(n_particles=400)
    sensor = BearingSensor(config.bearing_sigma)
    seekers = POSES[None]
    z = np.stack(_readings(1, 3, seed=4))[:, :, None]  # (1, S, T)
    fused, separate = ParticleBelief(config, 1), ParticleBelief(config, 1)
    a, b = [np.random.default_rng(9)], [np.random.default_rng(9)]
    fused.initialize(a)
    separate.initialize(b)
    mass = fused.advance(a, 1.0, z, seekers, sensor, 40.0)
    separate.predict(b, 1.0)
    separate.update(b, z, seekers, sensor)
    separate.resample(b)
    assert mass.shape == (1, 3, 1)
    assert np.array_equal(fused.particles, separate.particles)
    assert np.array_equal(mass, separate.mass_within(seekers, 40.0))


def test_fov_readings_must_be_zero_or_one() -> None:
    pf = ParticleFilter(config=ScenarioConfig(sensor="fov"), seed=0)
    before = pf.particles
    for z in (0.3, 7.0):
        with pytest.raises(ValueError, match="fov readings must be 0 or 1"):
            pf.update([z], [[100.0, 100.0, 0.0]])
    np.testing.assert_array_equal(pf.particles, before)
    pf.update([1.0], [[100.0, 100.0, 0.0]])


def test_the_particle_filter_takes_the_gaussian_filters_keywords_and_names() -> None:
    pf = ParticleFilter(entropy_bins=10, seed=0)
    assert pf.config.entropy_bins == 10
    pf.update([0.3], [[100.0, 100.0, 0.0]])
    np.testing.assert_array_equal(pf.P, pf.cov)
    quarter = ParticleFilter(config=ScenarioConfig(dt=0.25), seed=0)
    one = ParticleFilter(seed=0)
    quarter.predict()  # config.dt
    one.predict(0.25)
    for f in (quarter, one):
        f.update([0.3], [[100.0, 100.0, 0.0]])
    np.testing.assert_array_equal(quarter.particles, one.particles)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_a_bad_seed_is_a_value_error_naming_it(seed: object) -> None:
    with pytest.raises(
        ValueError, match=f"seed must be None or a non-negative integer, got {seed!r}"
    ):
        ParticleFilter(n_particles=100, seed=seed)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"rng must be a numpy\.random\.Generator, got int"):
        ParticleFilter(n_particles=100, rng=3)  # type: ignore[arg-type]
