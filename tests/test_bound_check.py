"""The Bayesian bound that holds by construction (``multiseek bound-check``): the regular prior,
its target motion, the recursion on averaged information, the bootstrap interval, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from baselines.bound_check import BOUND_CHECK_CONFIG, run_bound_check
from multiseek import bounds
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.world.dynamics import initial_targets, scripted_target_velocity


def _beta_pdf(u: np.ndarray, a: float) -> np.ndarray:
    norm = math.gamma(2 * a) / math.gamma(a) ** 2
    return norm * u ** (a - 1) * (1 - u) ** (a - 1)


@pytest.mark.parametrize("shape", [3.0, 4.0, 7.5])
@pytest.mark.parametrize("width", [1.0, 80.0])
def test_beta_prior_information_matches_numerical_integration(shape: float, width: float) -> None:
    """``E[(d log p / dx)^2]`` of Beta(a, a) on ``[0, width]`` by quadrature on a fine grid."""
    u = np.linspace(0.0, 1.0, 400_001)[1:-1]
    score = (shape - 1) * (1 / u - 1 / (1 - u)) / width  # d log p / dx, x = width u
    integrand = score**2 * _beta_pdf(u, shape)  # density of u; dx = width du cancels
    numeric = float(np.sum(integrand) * (u[1] - u[0]))
    assert bounds.beta_prior_information(shape, width) == pytest.approx(numeric, rel=2e-3)


def test_regular_prior_shape_must_exceed_two() -> None:
    with pytest.raises(ValueError, match="regular_prior_shape"):
        ScenarioConfig(regular_prior_shape=2.0)
    with pytest.raises(ValueError, match="shape"):
        bounds.beta_prior_information(1.5, 1.0)


def test_regular_prior_targets_follow_the_prior_and_the_linear_model() -> None:
    config = BOUND_CHECK_CONFIG.replace(n_targets=4000)
    rng = np.random.default_rng(5)
    targets, model_velocity = initial_targets(rng, config)
    low, high = config.patrol_margin, config.area_size - config.patrol_margin
    a = config.regular_prior_shape
    assert targets[:, :2].min() > low and targets[:, :2].max() < high
    assert np.abs(targets[:, 2:]).max() < config.prior_velocity
    np.testing.assert_array_equal(model_velocity, targets[:, 2:])
    beta_sd = math.sqrt(1 / (4 * (2 * a + 1)))  # Beta(a, a) on [0, 1]
    np.testing.assert_allclose(targets[:, :2].std(axis=0), beta_sd * (high - low), rtol=0.05)
    np.testing.assert_allclose(
        targets[:, 2:].std(axis=0), beta_sd * 2 * config.prior_velocity, rtol=0.05
    )
    flown, after = scripted_target_velocity(
        targets[None], np.zeros((1, 1, 3)), model_velocity[None], [rng], config
    )
    # p' - p - u dt ~ N(0, position_noise^2), u' - u ~ N(0, velocity_noise^2)
    position_step = (flown[0] - model_velocity) * config.dt
    np.testing.assert_allclose(position_step.std(), config.position_noise, rtol=0.05)
    np.testing.assert_allclose((after[0] - model_velocity).std(), config.velocity_noise, rtol=0.05)


def test_bayesian_covariance_without_readings_is_the_prediction() -> None:
    """With zero information the recursion is ``P_k = F P_{k-1} F^T + Q`` from ``J_0^-1``;
    uniform bootstrap weights give the plain mean."""
    config = BOUND_CHECK_CONFIG
    info = np.zeros((3, 5, 4, 4))
    cov = bounds.bayesian_covariance(info, config)
    f, q = bounds.transition_matrix(config), bounds.process_noise(config)
    p = np.linalg.inv(bounds.regular_prior_information(config))
    for k in range(5):
        p = f @ p @ f.T + q
        np.testing.assert_allclose(cov[k], p, rtol=1e-9)
    rng = np.random.default_rng(0)
    info = rng.uniform(0, 1, size=(3, 5, 1, 1)) * np.eye(4)
    weighted = bounds.bayesian_covariance(info, config, np.full((2, 3), 1 / 3))
    np.testing.assert_allclose(weighted[1], bounds.bayesian_covariance(info, config), rtol=1e-12)


def test_bayesian_bound_needs_the_regular_prior_scenario() -> None:
    with pytest.raises(ValueError, match="regular_prior"):
        bounds.bayesian_covariance(np.zeros((1, 2, 4, 4)), ScenarioConfig())


def test_wall_contacts_detects_a_reflection() -> None:
    t = np.zeros((2, 3, 4))
    t[:, :, 0] = [[5.0, 6.0, 7.0], [1.0, 0.5, 0.2]]
    t[:, 1:, 2] = [[1.0, 1.0], [-0.5, -0.3]]
    assert bounds.wall_contacts(t, BOUND_CHECK_CONFIG).tolist() == [False, False]
    t[1, 2, 0] = 0.1  # reflected: the flown step is not the recorded velocity
    t[1, 2, 2] = 0.3
    assert bounds.wall_contacts(t, BOUND_CHECK_CONFIG).tolist() == [False, True]


def test_no_controller_is_significantly_more_efficient_than_the_bound() -> None:
    """30 episodes of hover, random and circle: the upper end of every efficiency interval is
    at least 1, no target touched a wall, and the oracle filter is not far below the bound."""
    result = run_bound_check(
        ("hover", "random", "circle"),
        episodes=30,
        oracle_particles=5000,
        resamples=500,
        progress=False,
    )
    for name, row in result.results.items():
        low, high = row["efficiency_ci95"]
        assert low <= row["efficiency"] <= high, name
        assert high >= 1.0, (name, row["efficiency_ci95"])
        assert row["wall_contacts"] == 0, name
        assert row["oracle_efficiency"] > 0.8, name
        assert row["efficiency"] == pytest.approx(row["rms_error"] / row["bound_rms"])


def test_bound_check_cli_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "b.json"
    argv = ["bound-check", "--controllers", "hover,circle", "--episodes", "3"]
    argv += ["--oracle-particles", "500", "--no-progress", "--json", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["episodes"] == 3 and data["config"]["target_motion"] == "regular_prior"
    for name in ("hover", "circle"):
        row = data["results"][name]
        for key in ("rms_error", "bound_rms", "efficiency", "efficiency_ci95", "oracle_rms"):
            assert key in row, (name, key)
        assert len(row["efficiency_ci95"]) == 2
        assert len(row["per_step_rms"]) == len(row["per_step_bound"]) == 100
    assert "efficiency" in capsys.readouterr().out
    assert main(["bound-check", "--episodes", "1"]) == 2
    argv = ["bound-check", "--controllers", "circle", "--episodes", "2", "--oracle-particles"]
    argv += ["0", "--action-mode", "continuous", "--no-progress", "--json", str(out)]
    assert main(argv) == 0
    assert json.loads(out.read_text())["config"]["action_mode"] == "continuous"
