"""What every Gaussian bearing filter (EKF, UKF) must do: recover from a divergence, never NaN."""

from __future__ import annotations

import numpy as np
import pytest
from filter_helpers import SIGMA, bearings, env_trace, is_spd
from hypothesis import given, settings
from hypothesis import strategies as st
from script_helpers import load_benchmark

from multiseek.belief import BearingEKF, BearingUKF, EKFBelief, ParticleBelief, UKFBelief
from multiseek.belief.gaussian import GaussianBearingFilter
from multiseek.config import ScenarioConfig
from multiseek.world.sensors import BearingSensor

FILTERS = [BearingEKF, BearingUKF]
#: the env's Gaussian beliefs by name
BELIEFS: dict[str, type[EKFBelief]] = {"ekf": EKFBelief, "ukf": UKFBelief}


@pytest.fixture(scope="module", params=FILTERS, ids=lambda c: c.__name__)
def filter_class(request: pytest.FixtureRequest) -> type[GaussianBearingFilter]:
    """Each standalone Gaussian filter in turn."""
    return request.param


@pytest.fixture(scope="module", params=list(BELIEFS))
def belief(request: pytest.FixtureRequest) -> str:
    """The name of each Gaussian belief of the env in turn."""
    return request.param


def test_divergence_reinitialises_from_the_next_reading_without_nan(
    filter_class: type[GaussianBearingFilter],
) -> None:
    f = filter_class()
    pose = np.array([[50.0, 50.0, 0.0]])
    f.update([0.5], pose)
    f.filterpy_filter.P = np.full((4, 4), np.nan)  # as if the arithmetic had broken down
    f.predict(1.0)
    assert np.all(np.isfinite(f.estimate)) and is_spd(f.cov)
    assert f.update([0.5], pose) is True
    assert f.resets == 1
    assert np.all(np.isfinite(f.estimate)) and is_spd(f.cov)
    assert f.update([0.52], pose) is False


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_seekers=st.integers(1, 3),
    steps=st.integers(1, 40),
    dt=st.floats(0.0, 3.0),
)
def test_never_nan_and_covariance_stays_symmetric_positive_definite(
    filter_class: type[GaussianBearingFilter], seed: int, n_seekers: int, steps: int, dt: float
) -> None:
    rng = np.random.default_rng(seed)
    f = filter_class()
    target = rng.uniform(0, 200, 2)
    vel = rng.uniform(-2, 2, 2)
    poses = np.column_stack(
        [rng.uniform(0, 200, (n_seekers, 2)), rng.uniform(0, 2 * np.pi, n_seekers)]
    )
    for _ in range(steps):
        target = np.clip(target + vel * dt, 0, 200)
        # seekers wander anywhere, even on top of the target
        poses[:, :2] = np.clip(poses[:, :2] + rng.normal(0, 8, (n_seekers, 2)), 0, 200)
        poses[:, 2] = rng.uniform(0, 2 * np.pi, n_seekers)
        if rng.random() < 0.1:
            poses[0, :2] = target
        f.predict(dt)
        f.update(bearings(rng, target, poses, sigma=rng.choice([SIGMA, 0.5])), poses)
        x, p = f.estimate, f.cov
        assert np.all(np.isfinite(x))
        assert np.all((x[:2] >= 0) & (x[:2] <= 200))
        assert np.array_equal(p, p.T)
        assert is_spd(p), p
        assert np.isfinite(f.entropy())


def test_due_north_readings_near_zero_and_two_pi_do_not_blow_up(
    filter_class: type[GaussianBearingFilter],
) -> None:
    pose = np.array([[100.0, 100.0, 0.0]])
    for z_first in (1e-4, 2 * np.pi - 1e-4):
        f = filter_class()
        f.update([z_first], pose)
        start = f.estimate
        # the target is due north: alternate readings just above 0 and just below 2 pi
        for k in range(20):
            f.predict(1.0)
            z = 0.01 if k % 2 == 0 else 2 * np.pi - 0.01
            f.update([z], pose)
            # the innovation is wrapped, never ~2 pi (the UKF: its sigma points straddle north)
            residual = np.asarray(f.filterpy_filter.y).ravel()[0]
            assert abs(float(residual)) < 0.1, "residual must be wrapped"
        est = f.estimate
        assert abs(est[1] - 100.0) < 5.0, (start, est)
        assert est[0] > 100.0
        assert is_spd(f.cov)


def test_the_env_on_a_gaussian_belief_passes_pettingzoo_parallel_api_test(belief: str) -> None:
    from pettingzoo.test import parallel_api_test

    import multiseek

    parallel_api_test(multiseek.parallel_env(belief=belief), num_cycles=60)
    parallel_api_test(
        multiseek.parallel_env(belief=belief, n_seekers=2, n_targets=2), num_cycles=30
    )


def test_the_env_on_a_gaussian_belief_passes_pettingzoo_aec_api_and_render_tests(
    belief: str,
) -> None:
    from pettingzoo.test import api_test, render_test

    import multiseek

    api_test(multiseek.env(belief=belief), num_cycles=30)
    render_test(lambda render_mode=None: multiseek.env(render_mode=render_mode, belief=belief))


def test_the_env_on_a_gaussian_belief_is_deterministic_for_a_seed(belief: str) -> None:
    first, second = env_trace(belief), env_trace(belief)
    assert all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    assert all(np.all(np.isfinite(x)) for x in first)


def test_the_env_on_a_gaussian_belief_runs_a_whole_episode_with_the_particle_env_info_keys(
    belief: str,
) -> None:
    import multiseek

    keys = []
    for name in ("particle", belief):
        env = multiseek.parallel_env(belief=name)
        env.reset(seed=1)
        steps = 0
        while env.agents:
            _, _, _, _, infos = env.step({"seeker_0": steps % 13})
            steps += 1
            info = infos["seeker_0"]
            assert np.isfinite(info["entropy"]).all()
            assert np.isfinite(info["estimate"]).all()
        assert steps == env.config.max_steps
        keys.append(set(info))
    assert keys[0] == keys[1]


def test_a_gaussian_belief_has_the_particle_belief_shapes_and_samples_its_gaussian(
    belief: str,
) -> None:
    c = ScenarioConfig(n_seekers=2, n_targets=2, n_particles=300, belief=belief)
    b = 3
    rngs = [np.random.default_rng(i) for i in range(b)]
    seekers = np.tile(np.array([[40.0, 50.0, 0.0], [150.0, 160.0, 1.0]]), (b, 1, 1))
    targets = np.tile(np.array([[100.0, 120.0, 1.0, 0.0], [30.0, 170.0, 0.0, -1.0]]), (b, 1, 1))
    sensor = BearingSensor(c.bearing_sigma)
    gaussian, pf = BELIEFS[belief](c, b), ParticleBelief(c.replace(belief="particle"), b)
    for each in (gaussian, pf):
        each.initialize(rngs)
        z = sensor.sample(rngs, seekers, targets)
        each.predict(rngs, 1.0)
        flags = each.update(rngs, z, seekers, sensor)
        each.resample(rngs)
        assert flags.shape == (b, 2) and flags.dtype == bool
    for summary in ("estimate", "covariance", "spread", "entropy", "image"):
        assert getattr(gaussian, summary)().shape == getattr(pf, summary)().shape, summary
    assert gaussian.mass_within(seekers, 15.0).shape == pf.mass_within(seekers, 15.0).shape
    assert gaussian.particles.shape == pf.particles.shape == (b, 2, 300, 4)
    assert gaussian.particles.dtype == pf.particles.dtype
    assert gaussian.weights.shape == (b, 2, 300)
    entropy = gaussian.entropy()
    assert np.all(entropy > 0) and np.all(entropy <= np.log(2500) + 1e-9)
    img = gaussian.image()
    assert img.min() >= 0 and img.max() == pytest.approx(1.0)
    # the samples carry the Gaussian's moments (before the walls fold them)
    mean = gaussian.particles[0, 0].astype(float).mean(axis=0)
    assert np.allclose(mean[:2], gaussian.estimate()[0, 0, :2], atol=1.0)


def test_bad_inputs_raise_value_error_naming_the_argument(
    filter_class: type[GaussianBearingFilter],
) -> None:
    f = filter_class()
    pose = np.array([[50.0, 50.0, 0.0]])
    with pytest.raises(ValueError, match="z must be finite"):
        f.update([np.nan], pose)
    with pytest.raises(ValueError, match="seeker_poses must have shape"):
        f.update([0.1, 0.2], pose)
    with pytest.raises(ValueError, match="seeker_poses must be finite"):
        f.update([0.1], [[np.inf, 0.0, 0.0]])
    with pytest.raises(ValueError, match="z must be an array"):
        f.update("north", pose)
    with pytest.raises(ValueError, match="dt"):
        f.predict(-1.0)
    with pytest.raises(ValueError, match="dt must be a non-negative number of seconds, got True"):
        f.predict(True)  # a flag is not a duration
    with pytest.raises(ValueError, match="area_size"):
        filter_class(area_size=-1.0)
    with pytest.raises(ValueError, match="config must be a ScenarioConfig"):
        filter_class(config="default")  # type: ignore[arg-type]


def test_a_first_reading_just_out_of_the_area_from_a_wall_starts_a_wide_range_prior(
    filter_class: type[GaussianBearingFilter],
) -> None:
    # the seeker on the south wall; the target at (2, 150) reads 87.7 deg, a noisy 92 deg
    # points out of the area: the range prior runs along the bearings within 3 sigma that
    # point in, not a metre from the seeker
    f = filter_class()
    f.update([np.radians(92.0)], [[0.0, 100.0, 0.0]])
    error = f.estimate[:2] - np.array([2.0, 150.0])
    nees = float(error @ np.linalg.solve(f.cov[:2, :2], error))
    assert np.sqrt(f.cov[1, 1]) > 10.0  # metres of range spread, not centimetres
    assert nees < 13.8  # inside the 99.9 % bound of chi^2 with 2 dof
    assert np.linalg.norm(error) < 30.0


def test_gaussian_filters_refuse_the_fov_sensor_and_predict_by_config_dt(
    filter_class: type[GaussianBearingFilter],
) -> None:
    with pytest.raises(ValueError, match="supports only the bearing sensor, got sensor='fov'"):
        filter_class(config=ScenarioConfig(sensor="fov"))
    quarter, one = filter_class(config=ScenarioConfig(dt=0.25)), filter_class()
    for f in (quarter, one):
        f.update([0.3], [[100.0, 100.0, 0.0]])
    quarter.predict()  # config.dt = 0.25 s
    one.predict(0.25)
    np.testing.assert_array_equal(quarter.estimate, one.estimate)
    np.testing.assert_array_equal(quarter.cov, one.cov)


def test_several_first_readings_start_the_same_in_any_order_and_consistent(
    filter_class: type[GaussianBearingFilter],
) -> None:
    # two seekers looking at each other past the target: a long thin posterior between them
    sensor = BearingSensor(np.radians(5.0))
    target = np.array([80.0, 40.0, 0.0, 0.0])
    seekers = np.array([[20.0, 20.0, 0.0], [180.0, 100.0, np.pi]])
    z = sensor.readings_from_noise(seekers[None], target[None, None], np.zeros((1, 2, 1)))[0, :, 0]
    a, b = filter_class(), filter_class()
    a.update(z, seekers)
    b.update(z[::-1], seekers[::-1])
    np.testing.assert_array_equal(a.estimate, b.estimate)
    np.testing.assert_array_equal(a.cov, b.cov)
    e = a.estimate[:2] - target[:2]
    assert e @ np.linalg.solve(a.cov[:2, :2], e) < 5.991  # inside its 95 % ellipse
    # seeker 0's range prior with seeker 1's bearing fused at its mean was 54 m off at NEES 73


@pytest.mark.parametrize("n_seekers", [2, 3])
def test_first_readings_of_random_geometries_are_consistent(
    filter_class: type[GaussianBearingFilter], n_seekers: int
) -> None:
    """NEES of the start from S noisy bearings over random seekers and targets (the trials of
    ``benchmarks/first_readings.py``): the moments of the posterior have a mean NEES of 2 (two
    position dimensions)."""
    start = load_benchmark("first_readings").trials(filter_class, n_seekers, 300, 10_000)
    assert 1.6 < start["mean_nees"] < 2.4
    assert start["within_95"] > 0.92
