"""The statistics of ``benchmarks/learned_seeds.py``: known answers for the t and Welch
intervals over training seeds, and the median-seed choice by the selection seeds."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from script_helpers import load_benchmark


@pytest.fixture(scope="module")
def learned_seeds():  # type: ignore[no-untyped-def]
    return load_benchmark("learned_seeds")


def test_t_interval_of_three_seeds(learned_seeds) -> None:  # type: ignore[no-untyped-def]
    mean, low, high = learned_seeds.t_interval(np.array([1.0, 2.0, 3.0]))
    # mean 2, sd 1, t(0.975, 2) = 4.302653: half width 4.302653 / sqrt(3)
    assert mean == pytest.approx(2.0)
    assert high - mean == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    assert mean - low == pytest.approx(high - mean)


def test_welch_interval_equal_variances(learned_seeds) -> None:  # type: ignore[no-untyped-def]
    a, b = np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0, 4.0])
    diff, low, high = learned_seeds.welch_interval(a, b)
    # equal variances and sizes: df = 4, se = sqrt(1/3 + 1/3), t(0.975, 4) = 2.776445
    assert diff == pytest.approx(-1.0)
    assert diff - low == pytest.approx(high - diff)
    assert high - diff == pytest.approx(2.776445 * math.sqrt(2 / 3), rel=1e-6)


def test_selection_score_and_median_seed(learned_seeds, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    scores = {0: 3.0, 1: 2.0, 2: 4.0}
    for seed, score in scores.items():
        d = learned_seeds.run_dir(tmp_path, "td3", seed)
        d.mkdir(parents=True)
        history = [
            {"timesteps": 10, "average_cost": -3.0, "tracking_error_settled": 9.0},
            {"timesteps": 20, "average_cost": -2.0, "tracking_error_settled": score},
        ]
        (d / "td3.history.json").write_text(json.dumps({"history": history}))
        sidecar = {"timesteps": 20, "wall_time_s": 1.0, "command": "multiseek train"}
        (d / "td3.json").write_text(json.dumps(sidecar))
    picked = {s: learned_seeds.selection_score(learned_seeds.run_dir(tmp_path, "td3", s), "td3")
              for s in scores}  # fmt: skip
    assert {s: p["selection_settled_error"] for s, p in picked.items()} == scores
    assert all(p["best_at"] == 20 for p in picked.values())
    selection = {s: p["selection_settled_error"] for s, p in picked.items()}
    assert learned_seeds.median_seed(selection) == 0  # the median (3.0), not the best (seed 1)
