"""SPEC 4 metrics with known answers: one episode from its per-step records
(``summarize_episode``, ``EpisodeMetrics``) and many episodes (``summarize_episodes``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from multiseek.config import ScenarioConfig
from multiseek.metrics import (
    METRIC_NAMES,
    Z_95,
    EpisodeMetrics,
    summarize_episode,
    summarize_episodes,
)

CONFIG = ScenarioConfig()  # max_steps 100, settle_steps 25, localize_threshold 10 m
STEPS = CONFIG.max_steps


def _ttl(error: np.ndarray) -> int | None:
    quiet = np.zeros(len(error), dtype=bool)
    metrics = summarize_episode(
        error, quiet, np.zeros(len(error)), CONFIG.settle_steps, CONFIG.localize_threshold
    )
    return metrics["time_to_localize"]


def test_time_to_localize_from_the_first_step() -> None:
    assert _ttl(np.full(STEPS, 3.0)) == 1


def test_time_to_localize_never() -> None:
    assert _ttl(np.full(STEPS, 50.0)) is None


def test_time_to_localize_is_not_a_dip_under_the_threshold() -> None:
    error = np.full(STEPS, 30.0)
    error[10:20] = 2.0  # steps 11..20 under 10 m, then the estimate leaves again
    error[60:] = 4.0  # and stays under from step 61 on
    assert _ttl(error) == 61
    error[60:] = 30.0  # a dip that never comes back: never localised
    assert _ttl(error) is None


def test_time_to_localize_on_the_last_step() -> None:
    error = np.full(STEPS, 30.0)
    error[-1] = 9.0
    assert _ttl(error) == STEPS
    error[-1] = 30.0
    error[-2:] = 9.0
    assert _ttl(error) == STEPS - 1


def test_time_to_localize_exactly_at_the_threshold_is_not_localised() -> None:
    error = np.full(STEPS, 5.0)
    error[40] = CONFIG.localize_threshold  # step 41 is exactly 10 m: not under the threshold
    assert _ttl(error) == 42
    error[-1] = CONFIG.localize_threshold
    assert _ttl(error) is None
    assert _ttl(np.full(STEPS, np.nextafter(CONFIG.localize_threshold, 0.0))) == 1


def test_time_to_localize_counts_a_nan_error_as_not_localised() -> None:
    error = np.full(STEPS, 5.0)
    error[1] = np.nan  # an undefined estimate on step 2
    assert _ttl(error) == 3
    error[-1] = np.nan
    assert _ttl(error) is None


def test_errors_collisions_and_cost_of_one_episode() -> None:
    steps = np.arange(1, STEPS + 1, dtype=np.float64)
    error = steps.copy()  # error = step number (m)
    collided = np.zeros(STEPS, dtype=bool)
    collided[[0, 9, 99]] = True
    reward = -np.where(steps <= 50, 1.0, 3.0)
    m = summarize_episode(error, collided, reward, CONFIG.settle_steps, CONFIG.localize_threshold)
    assert m["tracking_error"] == pytest.approx(50.5)  # mean of 1..100
    assert m["tracking_error_settled"] == pytest.approx(63.0)  # mean of steps 26..100
    assert m["collision_rate"] == pytest.approx(0.03)
    assert m["average_cost"] == pytest.approx(-2.0)
    assert m["time_to_localize"] is None  # above 10 m on the last step
    assert set(m) == set(METRIC_NAMES)


def test_settled_error_of_a_short_episode_is_its_last_step() -> None:
    error = np.array([40.0, 30.0, 20.0])
    m = summarize_episode(error, np.zeros(3, dtype=bool), np.zeros(3), 25, 10.0)
    assert m["tracking_error_settled"] == 20.0
    assert m["paper_settled_error"] == pytest.approx(20.0 / 3)  # its last step's error over K
    with pytest.raises(ValueError, match="at least one step"):
        summarize_episode(np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0), 25, 10.0)


def test_episode_metrics_records_per_environment_and_drops_steps_past_the_end() -> None:
    config = CONFIG.replace(max_steps=4, settle_steps=2)
    records = EpisodeMetrics(config, batch_size=2)
    for step in range(1, 6):  # environment 1 runs one step past max_steps
        records.record(
            np.array([min(step, 4), step]),
            np.array([10.0 * step, 1.0]),
            np.array([step == 2, False]),
            np.array([-1.0, -float(step)]),
        )
    first, second = records.summary(0), records.summary(1)
    assert first["tracking_error"] == pytest.approx(np.mean([10, 20, 30, 50]))
    assert first["tracking_error_settled"] == pytest.approx(40.0)  # steps 3 and 4
    assert first["collision_rate"] == pytest.approx(0.25)
    assert second["average_cost"] == pytest.approx(-2.5)  # steps 1..4; step 5 is not kept
    assert second["time_to_localize"] == 1
    assert records.summary(0, steps=2)["tracking_error"] == pytest.approx(15.0)
    records.reset([0])
    assert records.summary(0)["tracking_error"] == 0.0
    assert records.summary(1) == second


def test_summarize_episodes_means_errors_and_intervals() -> None:
    rows = [
        {"tracking_error": 1.0, "collision_rate": 0.0, "time_to_localize": 10},
        {"tracking_error": 2.0, "collision_rate": 0.5, "time_to_localize": None},
        {"tracking_error": 6.0, "collision_rate": 0.1, "time_to_localize": 30},
    ]
    s = summarize_episodes(rows, names=("tracking_error", "collision_rate", "time_to_localize"))
    err = s.metrics["tracking_error"]
    assert err.mean == pytest.approx(3.0) and err.n == 3
    assert err.se == pytest.approx(math.sqrt(7.0 / 3.0))  # sample sd sqrt(7), over sqrt(3)
    assert err.ci95 == pytest.approx((3.0 - Z_95 * err.se, 3.0 + Z_95 * err.se))
    ttl = s.metrics["time_to_localize"]
    assert ttl.mean == pytest.approx(20.0) and ttl.n == 2  # over the episodes that localised
    assert s.localized_fraction == pytest.approx(2 / 3)
    assert s.mean_row() == {
        "episodes": 3,
        "tracking_error": pytest.approx(3.0),
        "collision_rate": pytest.approx(0.2),
        "time_to_localize": pytest.approx(20.0),
        "localized": pytest.approx(2 / 3),
    }
    row = s.mean_row(intervals=True)
    assert row["tracking_error_ci95"] == pytest.approx(list(err.ci95))
    assert row["time_to_localize_ci95"] == pytest.approx(list(ttl.ci95))


def test_summarize_episodes_with_one_or_no_defined_value() -> None:
    s = summarize_episodes(
        [{"tracking_error": 4.0, "time_to_localize": None}],
        names=("tracking_error", "time_to_localize"),
    )
    assert s.metrics["tracking_error"].mean == 4.0
    assert s.metrics["tracking_error"].se is None and s.metrics["tracking_error"].ci95 is None
    assert s.metrics["time_to_localize"].mean is None and s.metrics["time_to_localize"].n == 0
    assert s.localized_fraction == 0.0
    with pytest.raises(ValueError, match="at least one episode"):
        summarize_episodes([])
