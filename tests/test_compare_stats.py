"""Statistics of ``multiseek compare`` (per-episode records, intervals, paired differences),
the ``patrol_random`` target and the paper's Table 2 metric."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from baselines.evaluate import ComparisonResult, build_controller, compare, paired_differences
from baselines.render_episode import scenario
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import Z_95, summarize_episode
from multiseek.rollout import rollout
from multiseek.world.dynamics import initial_targets, scripted_target_velocity


@pytest.fixture(scope="module")
def result() -> ComparisonResult:
    return compare(["hover", "circle"], episodes=3, workers=1, floor=False, progress=False)


def test_per_episode_records_are_the_episodes_metrics(result: ComparisonResult) -> None:
    config = scenario("patrol", 1)
    env = MultiSeekEnv(config=config)
    summary = result.summary()
    for name in ("hover", "circle"):
        records = summary[name]["per_episode"]
        assert [r["seed"] for r in records] == [0, 1, 2]
        controller = build_controller(name, config)
        for record in records:
            ep = rollout(env, dict.fromkeys(env.seekers, controller), seed=record["seed"])
            for key in ("tracking_error", "tracking_error_settled", "collision_rate"):
                assert record[key] == ep.metrics[key], (name, key)
            assert record["paper_settled_error"] == ep.metrics["paper_settled_error"]
            assert record["localized"] == (ep.metrics["time_to_localize"] is not None)
            assert record["decision_ms"] > 0
        values = np.array([r["tracking_error_settled"] for r in records])
        half = Z_95 * values.std(ddof=1) / math.sqrt(len(values))
        np.testing.assert_allclose(
            summary[name]["tracking_error_settled_ci95"],
            [values.mean() - half, values.mean() + half],
        )
        localized = np.mean([r["localized"] for r in records])
        assert summary[name]["localized_fraction"] == localized


def test_paired_differences_are_means_of_per_episode_differences(
    result: ComparisonResult,
) -> None:
    """Normal approximation: mean +- 1.96 sd / sqrt(n) of the per-seed differences."""
    summary = result.summary()
    paired = paired_differences(result, "hover")
    assert list(paired) == ["circle"]
    for key in ("tracking_error_settled", "collision_rate", "paper_settled_error"):
        diffs = np.array(
            [
                c[key] - h[key]
                for c, h in zip(
                    summary["circle"]["per_episode"], summary["hover"]["per_episode"], strict=True
                )
            ]
        )
        assert paired["circle"][key] == pytest.approx(diffs.mean())
        half = Z_95 * diffs.std(ddof=1) / math.sqrt(len(diffs))
        np.testing.assert_allclose(
            paired["circle"][f"{key}_ci95"], [diffs.mean() - half, diffs.mean() + half]
        )
        assert paired["circle"][f"{key}_n"] == 3
    with pytest.raises(ValueError, match="--vs"):
        paired_differences(result, "mpc")
    assert result.to_json(vs="hover")["results"]["circle"]["paired"]["vs"] == "hover"


def test_compare_cli_vs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "c.json"
    argv = ["compare", "--controllers", "hover,circle", "--episodes", "2", "--workers", "1"]
    argv += ["--no-floor", "--no-progress", "--vs", "hover", "--json", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert "paired" in data["results"]["circle"] and "paired" not in data["results"]["hover"]
    assert len(data["results"]["circle"]["per_episode"]) == 2
    assert "paired differences against hover" in capsys.readouterr().out
    assert main([*argv[:-4], "--vs", "greedy"]) == 2


def test_paper_settled_error_known_answer() -> None:
    """The paper's Table 2: the error summed over steps 26-100, divided by 100."""
    error = np.arange(1.0, 101.0)  # error k at step k
    metrics = summarize_episode(error, np.zeros(100, bool), np.zeros(100), 25, 10.0)
    assert metrics["paper_settled_error"] == pytest.approx(sum(range(26, 101)) / 100)  # 47.25
    assert metrics["tracking_error_settled"] == pytest.approx(63.0)  # mean of 26..100


def test_patrol_random_starts_anywhere_on_the_inner_box_along_its_edge() -> None:
    config = ScenarioConfig(target_motion="patrol_random", n_targets=2000)
    targets, waypoints = initial_targets(np.random.default_rng(3), config)
    low, high = config.patrol_margin, config.area_size - config.patrol_margin
    pos, vel = targets[:, :2], targets[:, 2:]
    on_ns = np.isclose(pos[:, 0], low) | np.isclose(pos[:, 0], high)  # a north/south edge
    on_ew = np.isclose(pos[:, 1], low) | np.isclose(pos[:, 1], high)
    assert np.all(on_ns | on_ew)
    assert pos.min() >= low - 1e-9 and pos.max() <= high + 1e-9
    np.testing.assert_allclose(np.hypot(vel[:, 0], vel[:, 1]), config.target_speed)
    # along the edge: no velocity across it
    np.testing.assert_allclose(vel[on_ns & ~on_ew, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(vel[on_ew & ~on_ns, 1], 0.0, atol=1e-12)
    # continuous: no two starts alike, all four edges and both senses
    assert len(np.unique(np.round(pos, 9), axis=0)) == len(pos)
    for edge in (pos[:, 0] == low, pos[:, 0] == high, pos[:, 1] == low, pos[:, 1] == high):
        assert edge.sum() > 300
    assert set(np.unique(waypoints[:, 1])) == {-1.0, 1.0}
    # 100 steps: still on the perimeter, never faster than target_speed
    state, wp = targets[None].copy(), waypoints[None]
    for _ in range(100):
        velocity, wp = scripted_target_velocity(state, np.zeros((1, 1, 3)), wp, [], config)
        assert np.hypot(velocity[..., 0], velocity[..., 1]).max() <= config.target_speed + 1e-9
        state[..., :2] += velocity * config.dt
        state[..., 2:] = velocity
    p = state[0, :, :2]
    near_edge = np.minimum(np.abs(p - low), np.abs(p - high)).min(axis=1)
    assert near_edge.max() < 1e-6


def test_patrol_random_episode_runs() -> None:
    """Through the env: the target starts on the inner box's perimeter at ``target_speed``
    along its edge, and every step of the episode keeps it on the perimeter, moving
    ``target_speed * dt`` (a little less across a corner)."""
    env = MultiSeekEnv(config=scenario("patrol_random", 1))
    config = env.config
    controller = build_controller("circle", config)
    ep = rollout(env, dict.fromkeys(env.seekers, controller), seed=4, record=True)
    assert math.isfinite(ep.metrics["tracking_error_settled"])
    low, high = config.patrol_margin, config.area_size - config.patrol_margin
    track = np.stack(ep.targets)[:, 0]  # (steps + 1, 4), the start first
    assert len(track) == config.max_steps + 1
    (north, east), velocity = track[0, :2], track[0, 2:]
    assert low <= north <= high and low <= east <= high
    on_ns, on_ew = north in (low, high), east in (low, high)  # a north/south, east/west edge
    assert on_ns != on_ew  # on one edge (a continuous draw misses the corners)
    assert np.hypot(*velocity) == pytest.approx(config.target_speed)
    assert velocity[0 if on_ns else 1] == 0.0  # along that edge, none across it
    pos = track[:, :2]
    assert np.minimum(np.abs(pos - low), np.abs(pos - high)).min(axis=1).max() < 1e-9
    assert pos.min() >= low - 1e-9 and pos.max() <= high + 1e-9
    steps = np.hypot(*np.diff(pos, axis=0).T)
    assert steps.max() == pytest.approx(config.target_speed * config.dt)
    assert np.mean(np.isclose(steps, config.target_speed * config.dt)) > 0.9


def test_compare_states_the_collision_weight_each_row_was_trained_with(
    result: ComparisonResult,
) -> None:
    from baselines.evaluate import trained_collision_weight
    from baselines.model_io import read_sidecar

    summary = result.summary()
    assert summary["hover"]["trained_collision_weight"] is None
    assert summary["circle"]["collision_weight"] == result.config.collision_weight
    models = Path(__file__).resolve().parent.parent / "multiseek" / "models"
    controller = build_controller("td3", scenario("patrol", 1))
    expected = read_sidecar(models / "td3.zip")["config"]["collision_weight"]
    assert trained_collision_weight(controller) == expected
