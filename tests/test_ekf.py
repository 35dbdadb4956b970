"""The EKF (standalone and as the env's belief) and the standalone particle filter (issue 5);
what the EKF shares with the UKF is tested in ``test_gaussian_filters``."""

from __future__ import annotations

import numpy as np
import pytest
from filter_helpers import SIGMA, localise

from multiseek.belief import BearingEKF, EKFBelief, ParticleFilter
from multiseek.config import ScenarioConfig
from multiseek.world.sensors import BearingSensor


def test_ekf_localises_stationary_target_from_two_seekers_at_right_angles() -> None:
    errors = localise(lambda seed: BearingEKF(), range(30))
    assert np.median(errors) < 5.0, errors


def test_particle_filter_standalone_localises_stationary_target() -> None:
    errors = localise(lambda seed: ParticleFilter(seed=seed), range(20))
    assert np.median(errors) < 5.0, errors


def test_prior_comes_from_the_first_bearing_not_the_target() -> None:
    f = BearingEKF()
    before = f.estimate
    assert np.allclose(before[:2], [100.0, 100.0])
    pose = np.array([[100.0, 100.0, 0.0]])
    f.update([np.pi / 2], pose)  # due east of a seeker at the centre facing north
    est = f.estimate
    # range prior along the bearing: mean 2/3 of its length, the longest way to the east wall
    # over the bearings within 3 sigma (5 deg) of the reading, 100 m / cos(15 deg)
    length = 100.0 / np.cos(np.radians(15.0))
    assert est[0] == pytest.approx(100.0, abs=1e-6)
    assert est[1] == pytest.approx(100.0 + 2.0 * length / 3.0, abs=1e-6)
    assert f.cov[1, 1] == pytest.approx(length**2 / 18.0)
    assert f.cov[1, 1] > 10 * f.cov[0, 0]  # long along the bearing, thin across
    assert f.cov[2, 2] == pytest.approx(4.0 / 3.0)  # the PF's uniform [-2, 2] velocity prior


def test_ekf_jacobian_matches_bearing_sensor_and_finite_differences() -> None:
    x = np.array([120.0, 80.0, 1.0, -0.5])
    poses = np.array([[60.0, 100.0, 0.3], [150.0, 20.0, 2.0]])
    f = BearingEKF(bearing_sigma_deg=np.degrees(SIGMA))
    jac = f.state_jacobian(x, poses)
    sensor = BearingSensor(SIGMA)
    assert np.allclose(jac[:, :2], sensor.jacobian(poses, x[None, :2]))
    assert np.all(jac[:, 2:] == 0.0)
    eps = 1e-6
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = eps
        ahead = sensor.relative_bearing(poses, (x + dx)[None])
        behind = sensor.relative_bearing(poses, (x - dx)[None])
        assert np.allclose(jac[:, i], (ahead - behind) / (2 * eps), atol=1e-7)


def test_particle_filter_bad_inputs_raise_value_error_naming_the_argument() -> None:
    pose = np.array([[50.0, 50.0, 0.0]])
    pf = ParticleFilter(n_particles=100, seed=0)
    with pytest.raises(ValueError, match="z must be finite"):
        pf.update([np.nan], pose)
    with pytest.raises(ValueError, match="n_particles"):
        ParticleFilter(n_particles=0)


# ------------------------------------------------------------------ the batched belief
def test_ekf_belief_collision_mass_is_the_gaussian_mass_within_the_radius() -> None:
    c = ScenarioConfig(n_particles=4000)
    belief = EKFBelief(c, 1)
    f = belief.filters[0][0]
    f.initialized = True
    f.kf.x = np.array([[100.0], [100.0], [0.0], [0.0]])
    f.kf.P = np.diag([100.0, 100.0, 1.0, 1.0])  # 10 m std: P(r < 15) = 1 - exp(-15^2 / 200)
    belief._cached.clear()
    mass = belief.mass_within(np.array([[[100.0, 100.0, 0.0], [10.0, 10.0, 0.0]]]), 15.0)
    assert mass[0, 0, 0] == pytest.approx(1 - np.exp(-225 / 200), abs=0.02)
    assert mass[0, 1, 0] == 0.0


def test_ekf_belief_rejects_the_fov_sensor() -> None:
    with pytest.raises(ValueError, match="bearing"):
        EKFBelief(ScenarioConfig(sensor="fov"), 1)
