"""The UKF (standalone, as the env's belief, in ``multiseek track`` and ``compare-filters``); what
it shares with the EKF is tested in ``test_gaussian_filters``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from filter_helpers import bearings, env_trace, is_spd, localise

from multiseek.belief import BearingEKF, BearingUKF, UKFBelief
from multiseek.belief.ukf import angle_mean
from multiseek.config import ScenarioConfig
from multiseek.world.sensors import wrap_pi


# ------------------------------------------------------------------ the standalone filter
def test_ukf_converges_on_a_stationary_target_seen_from_a_circling_seeker() -> None:
    target = np.array([150.0, 60.0])
    errors = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        f = BearingUKF()
        for k in range(40):
            angle = 0.15 * k
            pose = np.array(
                [[100 + 40 * np.cos(angle), 100 + 40 * np.sin(angle), (angle + np.pi / 2)]]
            )
            f.predict(1.0)
            f.update(bearings(rng, target, pose), pose)
        errors.append(np.linalg.norm(f.estimate[:2] - target))
        assert is_spd(f.cov)
    assert np.median(errors) < 5.0, errors
    assert np.max(errors) < 15.0, errors


def test_ukf_localises_from_two_seekers_at_right_angles() -> None:
    errors = localise(lambda seed: BearingUKF(), range(20))
    assert np.median(errors) < 5.0, errors


def test_angle_mean_of_readings_straddling_north_is_north() -> None:
    weights = np.array([0.5, 0.5])
    mean = angle_mean(np.radians([[359.0], [1.0]]), weights)
    assert mean.shape == (1,)
    assert mean[0] == pytest.approx(0.0, abs=1e-12)  # not 180 degrees
    # columns are separate readings; relative bearings come unwrapped (e.g. 2 pi + 0.1)
    angles = np.array([[2 * np.pi - 0.1, np.pi - 0.2], [2 * np.pi + 0.1, np.pi + 0.2]])
    mean = angle_mean(angles, weights)
    assert np.all((mean >= -np.pi) & (mean < np.pi))
    assert np.allclose(wrap_pi(mean - np.array([0.0, np.pi])), 0.0, atol=1e-12)
    # unequal weights lean to the heavier side (the weighted resultant's direction)
    lean = angle_mean(np.radians([[350.0], [20.0], [170.0]]), np.array([0.75, 0.25, 0.0]))
    a, b = np.radians(350.0), np.radians(20.0)
    expected = np.arctan2(0.75 * np.sin(a) + 0.25 * np.sin(b), 0.75 * np.cos(a) + 0.25 * np.cos(b))
    assert lean[0] == pytest.approx(expected, abs=1e-12)
    # opposite angles of equal weight have no mean direction: the wrapped mean about the first
    flat = angle_mean(np.array([[0.2], [0.2 + np.pi]]), weights)
    assert np.isfinite(flat).all()
    with pytest.raises(ValueError, match="weights"):
        angle_mean(np.zeros((3, 1)), np.ones(2))


def test_ukf_prior_and_first_reading_are_the_ekfs() -> None:
    ukf, ekf = BearingUKF(), BearingEKF()
    np.testing.assert_array_equal(ukf.estimate, ekf.estimate)
    np.testing.assert_array_equal(ukf.cov, ekf.cov)
    pose = np.array([[100.0, 100.0, 0.0]])
    ukf.update([np.pi / 2], pose)
    ekf.update([np.pi / 2], pose)
    np.testing.assert_allclose(ukf.estimate, ekf.estimate, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ukf.cov, ekf.cov, rtol=1e-12, atol=1e-12)
    assert ukf.estimate[1] == pytest.approx(100.0 + 2.0 / 3.0 * 100.0 / np.cos(np.radians(15.0)))
    assert ukf.entropy() == pytest.approx(ekf.entropy())
    # before a reading, predict leaves the prior alone (as the EKF)
    fresh = BearingUKF(area_size=300.0)
    fresh.predict(5.0)
    assert np.allclose(fresh.estimate[:2], [150.0, 150.0])


def test_ukf_predict_moves_the_mean_at_its_velocity_and_grows_the_covariance() -> None:
    f = BearingUKF()
    f.update([0.5], np.array([[20.0, 20.0, 0.0]]))
    f.ukf.x = np.array([100.0, 100.0, 1.0, -0.5])
    before = f.cov
    f.predict(2.0)
    np.testing.assert_allclose(f.estimate, [102.0, 99.0, 1.0, -0.5], atol=1e-9)
    assert np.all(np.diag(f.cov) > np.diag(before))
    # a linear motion model: the unscented transform is the Kalman predict exactly
    fmat = np.eye(4)
    fmat[0, 2] = fmat[1, 3] = 2.0
    expected = fmat @ before @ fmat.T + f.motion.process_noise(2.0)
    np.testing.assert_allclose(f.cov, expected, rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ the batched belief
def test_ukf_belief_holds_ukfs_and_rejects_the_fov_sensor() -> None:
    ukf = UKFBelief(ScenarioConfig(n_targets=2, belief="ukf"), 2)
    assert all(isinstance(f, BearingUKF) for row in ukf.filters for f in row)
    with pytest.raises(ValueError, match="bearing"):
        UKFBelief(ScenarioConfig(sensor="fov", belief="ukf"), 1)


def test_ukf_env_differs_from_the_ekf_env() -> None:
    ukf, ekf = env_trace("ukf"), env_trace("ekf")
    assert not all(np.array_equal(x, y) for x, y in zip(ukf, ekf, strict=True))


# ------------------------------------------------------------------ track and compare-filters
def test_track_filter_ukf_on_a_log_written_by_render(tmp_path: Path) -> None:
    from multiseek.cli import main

    log, gif = tmp_path / "LOG.csv", tmp_path / "ep.png"
    assert (
        main(["render", "--seed", "3", "--frames", "2", "--out", str(gif), "--log", str(log)]) == 0
    )
    out, js = tmp_path / "EST.csv", tmp_path / "t.json"
    argv = ["track", str(log), "--filter", "ukf", "--out", str(out), "--json", str(js)]
    assert main(argv) == 0
    summary = json.loads(js.read_text())
    assert summary["filter"] == "ukf"
    assert summary["steps"] == 100
    assert np.isfinite(summary["mean_error"]) and summary["final_error"] < 50.0
    lines = out.read_text().splitlines()
    assert len(lines) == 101 and lines[0].startswith("time,n,e,vn,ve")


def test_replaying_a_ukf_env_log_reproduces_the_env_estimates(tmp_path: Path) -> None:
    import multiseek
    from baselines.base import make
    from multiseek.rollout import rollout
    from multiseek.tracklog import LogRecorder, read_log, replay

    env = multiseek.parallel_env(belief="ukf")
    ctl = make("circle", env.config)
    rec = LogRecorder()
    episode = rollout(
        env,
        dict.fromkeys(env.seekers, ctl),
        seed=11,
        record=True,
        on_step=lambda e: rec.record_simulator(e.simulator),
    )
    path = tmp_path / "ukf.csv"
    rec.write(path)
    est = replay(read_log(path), "ukf")
    env_estimates = np.array(episode.estimates[1:])[:, 0]
    assert est.state.shape == env_estimates.shape == (100, 4)
    np.testing.assert_allclose(est.state, env_estimates, rtol=0, atol=1e-9)


def test_compare_filters_json_has_the_ukf_beside_the_others(tmp_path: Path) -> None:
    from baselines.filter_compare import FILTERS
    from multiseek.cli import main

    js = tmp_path / "cf.json"
    assert main(["compare-filters", "--episodes", "1", "--json", str(js)]) == 0
    results = json.loads(js.read_text())["results"]
    assert list(results) == list(FILTERS)
    assert {"particle", "bootstrap", "particle_50k", "ekf", "ukf"} <= set(results)
    for name, figures in results.items():
        for key in (
            "tracking_error_settled",
            "tracking_error_settled_median",
            "nees_in_bounds",
            "update_us",
        ):
            assert np.isfinite(figures[key]), (name, key)
        assert 0.0 <= figures["lost_episodes"] <= 1.0
        assert figures["resets"] >= 0
    # the bootstrap filter resamples every step; the reference carries 50,000 particles
    assert FILTERS["bootstrap"](ScenarioConfig(), 0).config.resample_ess == 1.0
    assert FILTERS["particle_50k"](ScenarioConfig(), 0).config.n_particles == 50_000
