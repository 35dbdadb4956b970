"""The one target motion model (``world.motion``) and the bearing sensor's math, with known
answers: the EKF, the bound and the particle filter assume the same motion in every
``motion_model``; the sensor's bearing, residual, Jacobian and Fisher information."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from multiseek import bounds
from multiseek.belief import BearingEKF, ParticleBelief
from multiseek.belief.ukf import BearingUKF
from multiseek.config import MOTION_MODELS, ScenarioConfig
from multiseek.world.dynamics import heading_of, move_targets
from multiseek.world.motion import TargetMotionModel, reflect_at_walls
from multiseek.world.sensors import BearingSensor, bearing_information_terms

SIGMA = np.radians(5.0)


def _config(motion_model: str) -> ScenarioConfig:
    # a wide velocity box: no particle of the test reaches the velocity clip or a wall
    return ScenarioConfig(
        motion_model=motion_model, prior_velocity=20.0, n_particles=200_000, n_targets=1
    )


# ------------------------------------------------------------------ the motion model
@pytest.mark.parametrize("motion_model", MOTION_MODELS)
def test_ekf_and_bound_use_the_motion_models_f_and_q(motion_model: str) -> None:
    config = _config(motion_model).replace(dt=0.5)
    model = TargetMotionModel.from_config(config)
    ekf = BearingEKF(config=config)
    ekf.update([0.3], [[50.0, 60.0, 0.0]])  # initialise, so that predict propagates
    ekf.predict(config.dt)
    np.testing.assert_array_equal(ekf.kf.F, model.transition(config.dt))
    np.testing.assert_array_equal(ekf.kf.Q, model.process_noise(config.dt))
    np.testing.assert_array_equal(bounds.transition_matrix(config), model.transition(config.dt))
    np.testing.assert_array_equal(bounds.process_noise(config), model.process_noise(config.dt))
    np.testing.assert_allclose(
        bounds.prior_information(config) @ model.prior_covariance(), np.eye(4), rtol=1e-12
    )
    fraction = config.manoeuvre_fraction if motion_model == "manoeuvre" else 0.0
    expected = (1 - fraction) * config.velocity_noise**2 + (
        fraction * config.manoeuvre_velocity_noise**2
    )
    assert ekf.kf.Q[2, 2] == pytest.approx(expected, rel=1e-12)
    assert ekf.kf.Q[0, 0] == pytest.approx(config.position_noise**2, rel=1e-12)


@pytest.mark.parametrize("motion_model", MOTION_MODELS)
def test_the_ukf_uses_the_motion_models_f_and_q(motion_model: str) -> None:
    config = _config(motion_model).replace(dt=0.5)
    model = TargetMotionModel.from_config(config)
    ukf = BearingUKF(config=config)
    ukf.update([0.3], [[50.0, 60.0, 0.0]])
    x = np.array([80.0, 90.0, 1.0, -0.5])
    np.testing.assert_array_equal(ukf.ukf.fx(x, config.dt), model.transition(config.dt) @ x)
    ukf.predict(config.dt)
    np.testing.assert_array_equal(ukf.ukf.Q, model.process_noise(config.dt))


def test_the_ekf_honours_the_manoeuvre_model() -> None:
    cv = BearingEKF(config=_config("cv")).motion.process_noise()
    manoeuvre = BearingEKF(config=_config("manoeuvre")).motion.process_noise()
    assert manoeuvre[2, 2] > 10 * cv[2, 2]
    assert manoeuvre[0, 0] == cv[0, 0]


@pytest.mark.parametrize("motion_model", MOTION_MODELS)
@pytest.mark.parametrize("particle_filter", ["regularised", "rao_blackwellised"])
def test_a_particle_cloud_predicts_f_x_and_q(motion_model: str, particle_filter: str) -> None:
    """A cloud started at one point far from the walls, predicted one step: mean ``F x``,
    covariance ``Q`` (the EKF's), within the sampling error of 200 000 particles. The
    Rao-Blackwellised filter's particles are velocity means: at a known velocity (variance 0)
    its belief (``covariance``, the mixture's) predicts the same ``Q``, the position cloud
    itself the position block of ``Q``."""
    config = _config(motion_model).replace(particle_filter=particle_filter)
    model = TargetMotionModel.from_config(config)
    belief = ParticleBelief(config, 1)
    x = np.array([100.0, 90.0, 1.0, -0.5])
    belief.state[...] = x.astype(np.float32)[:, None, None, None]
    if belief.rao_blackwellised:
        belief.velocity_variance[...] = 0.0
    belief.predict([np.random.default_rng(7)], config.dt)
    p = belief.particles[0, 0].astype(np.float64)
    n = p.shape[0]
    q = model.process_noise(config.dt)
    mean_error = p.mean(axis=0) - model.transition(config.dt) @ x
    assert np.all(np.abs(mean_error) < 5 * np.sqrt(np.diag(q) / n))
    cov = belief.covariance()[0, 0] if belief.rao_blackwellised else np.cov(p.T)
    # relative error of a sample variance: sqrt((kurtosis - 1) / n), under 1 % here
    np.testing.assert_allclose(np.diag(cov), np.diag(q), rtol=0.03)
    np.testing.assert_allclose(np.var(p[:, :2], axis=0), np.diag(q)[:2], rtol=0.03)
    off = cov - np.diag(np.diag(cov))
    scale = np.sqrt(np.outer(np.diag(q), np.diag(q)))
    assert np.all(np.abs(off) < 0.02 * scale)


def test_the_rao_blackwellised_cloud_predicts_the_velocity_uncertainty() -> None:
    """From one point whose velocity has variance ``p`` (m/s)^2 per axis, one step of the
    Rao-Blackwellised filter gives the mixture ``F diag(0, 0, p, p) F^T + Q``: the positions
    spread by ``p dt^2 + q``, the position and velocity correlated by ``p dt``."""
    config = _config("cv").replace(particle_filter="rao_blackwellised", dt=0.5)
    model = TargetMotionModel.from_config(config)
    belief = ParticleBelief(config, 1)
    x = np.array([100.0, 90.0, 1.0, -0.5])
    belief.state[...] = x.astype(np.float32)[:, None, None, None]
    p0 = 3.0
    belief.velocity_variance[...] = p0
    belief.predict([np.random.default_rng(8)], config.dt)
    f = model.transition(config.dt)
    expected = f @ np.diag([0.0, 0.0, p0, p0]) @ f.T + model.process_noise(config.dt)
    cov = belief.covariance()[0, 0]
    np.testing.assert_allclose(np.diag(cov), np.diag(expected), rtol=0.03)
    np.testing.assert_allclose([cov[0, 2], cov[1, 3]], [expected[0, 2], expected[1, 3]], rtol=0.05)
    assert abs(cov[0, 1]) < 0.02 * expected[0, 0]


def test_manoeuvre_slots_are_the_configured_fraction() -> None:
    model = TargetMotionModel.from_config(_config("manoeuvre"))
    sigma = model.velocity_noise_per_slot(1000)
    assert np.count_nonzero(sigma == model.manoeuvre_velocity_noise) == 200
    assert np.all(TargetMotionModel.from_config(_config("cv")).velocity_noise_per_slot(50) == 0.05)


def test_prior_samples_have_the_prior_moments() -> None:
    model = TargetMotionModel(
        area_size=100.0, position_noise=1.0, velocity_noise=0.1, prior_velocity=3.0
    )
    raw = model.sample_prior(np.random.default_rng(0), 200_000)
    assert raw.dtype == np.float32 and raw.shape == (200_000, 4)
    draws = raw.astype(np.float64)
    assert draws[:, :2].min() >= 0 and draws[:, :2].max() <= 100.0
    assert np.abs(draws[:, 2:]).max() <= 3.0
    np.testing.assert_allclose(draws.mean(axis=0), model.prior_mean(), atol=0.5)
    cov = np.cov(draws.T)
    np.testing.assert_allclose(np.diag(cov), np.diag(model.prior_covariance()), rtol=0.02)
    assert np.all(np.abs(np.corrcoef(draws.T) - np.eye(4)) < 0.01)  # independent axes


def test_wall_reflection_known_answers() -> None:
    pos = np.array([[-3.0, 50.0], [205.0, 200.0], [450.0, 0.0]])
    vel = np.array([[-4.0, 1.0], [6.0, 2.0], [9.0, -1.0]])
    reflect_at_walls(pos, vel, 200.0)
    np.testing.assert_array_equal(pos, [[3.0, 50.0], [195.0, 200.0], [0.0, 0.0]])
    np.testing.assert_array_equal(vel, [[4.0, 1.0], [-6.0, 2.0], [-9.0, -1.0]])


def test_positions_only_reflection_keeps_velocities() -> None:
    pos = np.array([[-3.0, 250.0]])
    reflect_at_walls(pos, None, 200.0)
    np.testing.assert_array_equal(pos, [[3.0, 150.0]])


def test_true_target_bounce_numbers_are_the_mirror_formula() -> None:
    """``move_targets`` (now through ``reflect_at_walls``) gives the numbers of the explicit
    mirror ``-p`` / ``2 area - p`` with the velocity flipped, clipped, on random bounces."""
    config = ScenarioConfig(area_size=150.0)
    rng = np.random.default_rng(3)
    targets = np.concatenate(
        [rng.uniform(-1.0, 151.0, (64, 3, 2)), rng.uniform(-40.0, 40.0, (64, 3, 2))], axis=-1
    )
    targets[..., :2] = np.clip(targets[..., :2], 0.0, 150.0)
    moved = move_targets(targets, targets[..., 2:], config)
    pos = targets[..., :2] + targets[..., 2:]
    low, high = pos < 0.0, pos > 150.0
    expected_pos = np.clip(np.where(low, -pos, np.where(high, 300.0 - pos, pos)), 0.0, 150.0)
    expected_vel = np.where(low | high, -targets[..., 2:], targets[..., 2:])
    assert (low | high).any()
    np.testing.assert_array_equal(moved[..., :2], expected_pos)
    np.testing.assert_array_equal(moved[..., 2:], expected_vel)


def test_true_targets_bounce_as_the_belief_reflects() -> None:
    config = ScenarioConfig()
    targets = np.array([[[1.0, 199.0, -3.0, 2.5], [100.0, 100.0, 1.0, 1.0]]])
    moved = move_targets(targets, targets[..., 2:], config)
    np.testing.assert_array_equal(moved[0, 0], [2.0, 198.5, 3.0, -2.5])
    np.testing.assert_array_equal(moved[0, 1], [101.0, 101.0, 1.0, 1.0])


def test_predict_mean_moves_without_noise_and_reflects() -> None:
    model = TargetMotionModel.from_config(ScenarioConfig())
    particles = np.array([[[10.0, 1.0, 2.0, -3.0], [150.0, 199.0, 1.0, 2.0]]])
    out = model.predict_mean(particles, 1.0)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out[0], [[12.0, 2.0, 2.0, 3.0], [151.0, 199.0, 1.0, -2.0]])


def test_bad_motion_parameters_are_named() -> None:
    with pytest.raises(ValueError, match="area_size"):
        TargetMotionModel(area_size=0.0, position_noise=1.0, velocity_noise=0.1, prior_velocity=1)
    with pytest.raises(ValueError, match="manoeuvre_fraction"):
        TargetMotionModel(
            area_size=10.0,
            position_noise=1.0,
            velocity_noise=0.1,
            prior_velocity=1,
            manoeuvre_fraction=1.5,
        )


# ------------------------------------------------------------------ the bearing sensor
def test_bearing_known_answers() -> None:
    sensor = BearingSensor(SIGMA)
    seeker = np.array([50.0, 50.0, np.pi / 2])
    east = np.array([50.0, 80.0])
    north = np.array([90.0, 50.0])
    assert sensor.absolute_bearing(seeker, east) == pytest.approx(np.pi / 2)
    assert sensor.absolute_bearing(seeker, north) == pytest.approx(0.0)
    assert sensor.relative_bearing(seeker, east) == pytest.approx(0.0)
    assert sensor.relative_bearing(seeker, north) == pytest.approx(-np.pi / 2)
    assert heading_of(np.array([0.0, 1.0])) == pytest.approx(np.pi / 2)
    assert heading_of(np.array([0.0, -1.0])) == pytest.approx(3 * np.pi / 2)


def test_wrapped_residual_known_answer() -> None:
    residual = BearingSensor(SIGMA).residual(np.radians(1.0), np.radians(359.0))
    assert residual == pytest.approx(np.radians(2.0))
    residual = BearingSensor(SIGMA).residual(np.radians(359.0), np.radians(1.0))
    assert residual == pytest.approx(np.radians(-2.0))
    assert -np.pi <= float(BearingSensor(SIGMA).residual(np.pi, 0.0)) < np.pi


def test_jacobian_matches_finite_differences_and_fisher_information() -> None:
    sensor = BearingSensor(SIGMA)
    seekers = np.array([[60.0, 100.0, 0.3], [150.0, 20.0, 2.0], [10.0, 10.0, 4.0]])
    point = np.array([120.0, 80.0])
    jac = sensor.jacobian(seekers, point[None])
    eps = 1e-6
    for i in range(2):
        dx = np.zeros(2)
        dx[i] = eps
        fd = (
            sensor.relative_bearing(seekers, (point + dx)[None])
            - sensor.relative_bearing(seekers, (point - dx)[None])
        ) / (2 * eps)
        np.testing.assert_allclose(jac[:, i], fd, atol=1e-9)
    info = sensor.fisher_information(seekers, point[None])
    np.testing.assert_allclose(info, jac[:, :, None] * jac[:, None, :] / SIGMA**2, rtol=1e-14)
    summed = sensor.fisher_information(seekers, point[None], summed=True)
    np.testing.assert_allclose(summed, info.sum(axis=0), rtol=1e-14)
    # one reading constrains the point across the line of sight only: rank 1, 1 / (sigma r)^2
    r = np.linalg.norm(point - seekers[0, :2])
    assert np.linalg.eigvalsh(info[0]) == pytest.approx([0.0, 1 / (SIGMA * r) ** 2], abs=1e-12)


def test_information_terms_on_numpy_and_casadi_agree_with_fisher_information() -> None:
    sensor = BearingSensor(SIGMA)
    dn, de = 30.0, -40.0
    info = sensor.fisher_information(np.zeros(3), np.array([dn, de]))
    terms = sensor.information_terms(np.float64(dn), np.float64(de), np.float64(dn * dn + de * de))
    np.testing.assert_allclose(terms, [info[0, 0], info[0, 1], info[1, 1]], rtol=1e-14)
    for symbol in (ca.SX, ca.MX):
        d = symbol.sym("d", 2)
        expr = bearing_information_terms(d[0], d[1], d[0] ** 2 + d[1] ** 2, SIGMA)
        value = ca.Function("info", [d], [ca.vertcat(*expr)])(ca.DM([dn, de]))
        np.testing.assert_allclose(np.asarray(value).ravel(), terms, rtol=1e-14)
