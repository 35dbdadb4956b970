"""The Rao-Blackwellised particle filter (``particle_filter="rao_blackwellised"``): each
particle carries the mean of a Gaussian velocity, one variance per filter, and predict
marginalises the velocity (``kernels.rao_blackwellised_factor``). Known answers: the variance
recursion and its fixed point, the step's covariance, the Kalman gain of a one-dimensional
check by Monte Carlo; the mixture covariance; the restarts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from multiseek.belief import kernels
from multiseek.belief.particle import ParticleBelief, musso_bandwidth
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity

ZERO_MOMENTS = tuple(np.zeros(1) for _ in range(10))


def _lower(entries: tuple) -> np.ndarray:
    """The 4x4 lower factor of ``_cholesky_entries``' 10 entries."""
    low = np.zeros((4, 4))
    low[np.tril_indices(4)] = [float(np.asarray(e).ravel()[0]) for e in entries]
    return low


def test_one_step_noise_is_the_marginalised_velocity() -> None:
    """With no jitter the step's noise covariance per axis is ``[[p dt^2 + q, p dt], [p dt,
    (p dt)^2 / (p dt^2 + q)]]`` (the position move and the mean's Kalman update), and the
    variance goes to ``p q / (p dt^2 + q) + q_v``."""
    p, dt, q, qv = 1.5, 0.5, 0.8, 0.01
    entries, nxt = kernels.rao_blackwellised_factor(ZERO_MOMENTS, 0.0, dt, q, qv, np.array([p]))
    low = _lower(entries)
    cov = low @ low.T
    s2 = p * dt * dt + q
    for a in (0, 1):  # [n, e, vn, ve]: position a, velocity a + 2
        assert cov[a, a] == pytest.approx(s2)
        assert cov[a, a + 2] == pytest.approx(p * dt)
        assert cov[a + 2, a + 2] == pytest.approx((p * dt) ** 2 / s2, rel=1e-5, abs=1e-9)
    assert cov[0, 1] == pytest.approx(0.0)
    assert cov[0, 3] == pytest.approx(0.0)
    assert float(nxt[0]) == pytest.approx(p * q / s2 + qv)


def test_the_mean_update_is_the_kalman_gain_by_monte_carlo() -> None:
    """One axis: velocity v ~ N(m, p), x' = x + v dt + w. Conditioning v on the move gives the
    mean ``m + K (x' - x - m dt)`` with ``K = p dt / s^2``: the filter's increments regress
    with that slope, and the residual variance of v is the next variance (before q_v)."""
    p, dt, q = 2.0, 1.0, 1.0
    rng = np.random.default_rng(0)
    v = rng.normal(0.0, math.sqrt(p), 400_000)
    move = v * dt + rng.normal(0.0, math.sqrt(q), v.size)
    slope = np.cov(v, move)[0, 1] / np.var(move)
    s2 = p * dt * dt + q
    assert slope == pytest.approx(p * dt / s2, rel=0.01)
    residual = np.var(v - slope * move)
    _, nxt = kernels.rao_blackwellised_factor(ZERO_MOMENTS, 0.0, dt, q, 0.0, np.array([p]))
    assert residual == pytest.approx(float(nxt[0]), rel=0.01)


def test_variance_reaches_the_fixed_point() -> None:
    """``p = p q / (p dt^2 + q) + q_v`` settles where ``p^2 dt^2 = q_v (p dt^2 + q)``: at the
    defaults (q = 1 m^2, q_v = 0.0025 (m/s)^2, dt = 1) p = 0.0513 (m/s)^2."""
    config = ScenarioConfig(particle_filter="rao_blackwellised")
    sim = Simulator(config, 2)
    sim.reset([np.random.default_rng(b) for b in range(2)])
    assert np.all(sim.belief.velocity_variance == config.prior_velocity**2 / 3)
    actions = np.random.default_rng(1).integers(0, 13, size=(80, 2, 1))
    for k in range(80):
        sim.step(discrete_velocity(actions[k]))
    qv, q = config.velocity_noise**2, config.position_noise**2
    fixed = (qv + math.sqrt(qv * qv + 4 * qv * q)) / 2  # the positive root, dt = 1
    assert fixed == pytest.approx(0.0513, abs=1e-4)
    assert sim.belief.velocity_variance == pytest.approx(np.full((2, 1, 1), fixed), rel=1e-3)


def test_covariance_is_the_mixtures_and_the_estimate_the_means() -> None:
    config = ScenarioConfig(particle_filter="rao_blackwellised", n_particles=500)
    belief = ParticleBelief(config, 1)
    belief.initialize([np.random.default_rng(3)])
    particles = belief.particles[0, 0].astype(np.float64)
    cov = belief.covariance()[0, 0]
    spread = np.cov(particles.T, bias=True)
    p = belief.velocity_variance[0, 0, 0]
    np.testing.assert_allclose(cov[:2, :2], spread[:2, :2], rtol=1e-9)
    np.testing.assert_allclose(np.diag(cov)[2:], np.diag(spread)[2:] + p, rtol=1e-9)
    np.testing.assert_allclose(belief.estimate()[0, 0], particles.mean(axis=0), rtol=1e-9)


def test_jitter_bandwidth_and_robust_settings() -> None:
    belief = ParticleBelief(ScenarioConfig(particle_filter="rao_blackwellised"), 1)
    assert belief.rao_blackwellised
    assert belief._jitter_h2 == pytest.approx((0.2 * musso_bandwidth(2000)) ** 2)
    assert belief._reset_after == ScenarioConfig().reset_after  # the regularised filter's
    assert belief._outlier_probability == ScenarioConfig().outlier_probability
    other = ParticleBelief(ScenarioConfig(particle_filter="regularised"), 1)
    assert other.velocity_variance.shape == (0, 0, 0)
    with pytest.raises(ValueError, match="rao_blackwellised_bandwidth"):
        ScenarioConfig(rao_blackwellised_bandwidth=-1.0)


def test_a_redrawn_filter_restarts_its_variance() -> None:
    """A reading impossible for every particle, ``reset_after`` steps in a row, re-draws the
    filter from the prior: its velocity variance is the prior's again, the other env's not.
    The seekers fly north, then east, so the range is observed and each belief is a blob
    around its target (a seeker holding still leaves a ray from itself, whose particles near
    the seeker make any bearing possible)."""
    config = ScenarioConfig(particle_filter="rao_blackwellised", target_motion="stationary")
    sim = Simulator(config, 2)
    sim.reset([np.random.default_rng(b) for b in range(2)])
    for k in range(30):
        velocity = np.zeros((2, 1, 2))
        velocity[..., 0 if k < 15 else 1] = 1.0  # [north, east], of the seeker's top speed
        sim.step(velocity)
    settled = sim.belief.velocity_variance.copy()
    assert np.all(settled < config.prior_velocity**2 / 3)
    seekers = sim.state.seekers
    offsets = sim.belief.state[:2, 0, 0] - seekers[0, 0, :2, None]  # env 0's particles (m)
    assert (
        np.hypot(*offsets).min() > 5.0
    )  # none near the seeker: the reversed reading is impossible
    for _ in range(config.reset_after):  # readings 180 degrees off in env 0 only
        z = sim.sensor.sample(sim.rngs, seekers, sim.state.targets)
        z[0] = (z[0] + math.pi) % (2 * math.pi)
        sim.belief.predict(sim.belief_rngs, config.dt)
        flags = sim.belief.update(sim.belief_rngs, z, seekers, sim.sensor)
        sim.belief.resample(sim.belief_rngs)
    assert flags[0, 0] and not flags[1, 0]
    assert (
        sim.belief.velocity_variance[0, 0, 0]
        == pytest.approx(
            config.prior_velocity**2
            / 3
            * config.position_noise**2
            / (config.prior_velocity**2 / 3 + config.position_noise**2)
            + config.velocity_noise**2
        )
        or sim.belief.velocity_variance[0, 0, 0] == config.prior_velocity**2 / 3
    )
    assert sim.belief.velocity_variance[1, 0, 0] < config.prior_velocity**2 / 3


def test_localises_a_constant_velocity_target_and_its_velocity() -> None:
    """Three seekers holding still around the area see constant-velocity targets: after 60
    steps the filters have the positions within 5 m and the velocities within 0.5 m/s on
    average over 8 environments (the median velocity within 0.25 m/s; a target that has just
    bounced off a wall is the slowest), each position within 10 m (at the start: the prior,
    tens of metres and about 1 m/s off)."""
    config = ScenarioConfig(
        particle_filter="rao_blackwellised", n_seekers=3, target_motion="constant_velocity"
    )
    sim = Simulator(config, 8)
    sim.reset([np.random.default_rng(40 + b) for b in range(8)])
    sim.state.seekers[:, :, :2] = [[30.0, 30.0], [170.0, 60.0], [100.0, 170.0]]
    for _ in range(60):
        sim.step(np.zeros((8, 3, 2)))
    est = sim.belief.estimate()[:, 0]
    truth = sim.state.targets[:, 0]
    position = np.hypot(*(est[:, :2] - truth[:, :2]).T)
    velocity = np.hypot(*(est[:, 2:] - truth[:, 2:]).T)
    assert position.mean() < 5.0 and velocity.mean() < 0.5
    assert np.all(position < 10.0) and np.median(velocity) < 0.25


@pytest.mark.parametrize("backend", ["numpy", "torch"])
@pytest.mark.parametrize("margin", [0.5, 2.0])
def test_the_box_margin_keeps_each_velocity_mean_inside_the_box(
    backend: str, margin: float
) -> None:
    """``rao_blackwellised_box_margin = k``: every velocity mean stays within ``prior_velocity
    - k sqrt(p)`` per axis (``p`` the filter's velocity variance after the step; the bound
    floored at 0). Without the margin the means reach the box itself (the premise)."""

    def means_and_variance(k: float) -> tuple[np.ndarray, np.ndarray]:
        config = ScenarioConfig(
            rao_blackwellised_box_margin=k, backend=backend, n_particles=600, prior_velocity=1.0
        )
        belief = ParticleBelief(config, 2) if backend == "numpy" else Simulator(config, 2).belief
        rngs = [np.random.default_rng(b) for b in range(2)]
        belief.initialize(rngs)
        for _ in range(6):
            belief.predict(rngs, config.dt)
        return np.abs(belief.particles[..., 2:]), belief.velocity_variance

    speeds, variance = means_and_variance(margin)
    bound = np.maximum(1.0 - margin * np.sqrt(variance[..., 0]), 0.0)  # (B, T)
    assert np.all(speeds <= bound[..., None, None].astype(np.float32))
    plain, _ = means_and_variance(0.0)
    assert plain.max() == np.float32(1.0)
    assert plain.max() > bound.max()


def test_the_box_margin_default_and_its_scope() -> None:
    """The margin's default is 0.5; another margin (0: the filter as it was before) moves the
    step's numbers; the field is checked at construction and only the Rao-Blackwellised filter
    uses it."""

    def episode(**fields: float | str) -> np.ndarray:
        sim = Simulator(ScenarioConfig(max_steps=20, **fields), 1)
        sim.reset([np.random.default_rng(4)])
        for k in range(15):
            sim.step(discrete_velocity(np.array([[k % 13]])))
        return sim.belief.particles.copy()

    assert ScenarioConfig().rao_blackwellised_box_margin == 0.5
    np.testing.assert_array_equal(episode(), episode(rao_blackwellised_box_margin=0.5))
    assert not np.array_equal(episode(), episode(rao_blackwellised_box_margin=0.0))
    np.testing.assert_array_equal(
        episode(particle_filter="bootstrap"),
        episode(particle_filter="bootstrap", rao_blackwellised_box_margin=0.5),
    )
    with pytest.raises(ValueError, match="rao_blackwellised_box_margin"):
        ScenarioConfig(rao_blackwellised_box_margin=-0.1)
