"""``benchmarks/training_seeds.py`` (docs/training_seeds.md) on made-up results whose answers
are known: the episodes a run's training began on, the differences and their Welch intervals."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats
from script_helpers import load_benchmark

training_seeds = load_benchmark("training_seeds")


def _rows(errors: dict[int, float]) -> list[dict[str, Any]]:
    return [{"seed": k, "tracking_error_settled": v} for k, v in errors.items()]


def test_welch_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(1.0, 1.0, 30), rng.normal(0.5, 2.0, 50)
    out = training_seeds.welch(a, b)
    test = stats.ttest_ind(a, b, equal_var=False)
    half = out["ci95"][1] - out["diff"]
    assert out["diff"] == pytest.approx(a.mean() - b.mean())
    # the interval and the p value of scipy's Welch test are of one t distribution
    se = abs(out["diff"] / test.statistic)
    assert half == pytest.approx(stats.t.ppf(0.975, test.df) * se)


def test_the_episodes_a_run_began_on_are_its_seed_and_the_next_seven() -> None:
    circle = {k: 2.0 for k in range(100)}
    # training seed 1: 1.0 m worse than circle on its seeds 1..8, 0.1 m elsewhere (with a little
    # spread so that the intervals are finite)
    run = {k: 2.0 + (1.0 if 1 <= k <= 8 else 0.1) + 0.001 * (k % 3) for k in range(100)}
    before = {"runs": {"td3": {"1": {"per_episode": _rows(run)}}}}
    out = training_seeds.seen_check(before, circle)["td3"]
    assert out["n_a"] == 8 and out["n_b"] == 92
    assert out["diff"] == pytest.approx(0.9, abs=0.002)


def test_the_whole_check_writes_its_json(tmp_path: Path) -> None:
    def algorithms(per_seed: list[float]) -> dict[str, Any]:
        return {"td3": {"tracking_error_settled_per_seed": per_seed}}

    seeds = range(100)
    files = {
        "before": {
            "runs": {"td3": {"0": {"per_episode": _rows({k: 3.0 + 0.01 * k for k in seeds})}}},
            "algorithms": algorithms([3.0, 3.2, 3.1]),
        },
        "after": {"algorithms": algorithms([2.9, 3.1, 3.0])},
        "circle": {"results": {"circle": {"per_episode": _rows(dict.fromkeys(seeds, 2.0))}}},
        "team": {
            "results": {
                "mappo": {"per_episode": _rows({k: 1.2 + 0.001 * k for k in seeds})},
                "greedy": {"per_episode": _rows(dict.fromkeys(seeds, 1.3))},
            }
        },
        "team-heldout": {
            "results": {
                "mappo": {
                    "per_episode": _rows({k: 1.3 + 0.001 * (k - 200) for k in range(200, 300)})
                },
                "greedy": {"per_episode": _rows(dict.fromkeys(range(200, 300), 1.3))},
            }
        },
    }
    argv = []
    for name, data in files.items():
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(data))
        argv += [f"--{name}", str(path)]
    out = tmp_path / "summary.json"
    import sys

    saved = sys.argv
    sys.argv = ["training_seeds.py", *argv, "--json", str(out)]
    try:
        training_seeds.main()
    finally:
        sys.argv = saved
    summary = json.loads(out.read_text())
    assert summary["retrained"]["td3"]["diff"] == pytest.approx(-0.1)
    # mappo - greedy: -0.1 + 0.001 k on 0-99, 0.001 (k - 200) on 200-299
    assert summary["team"]["diff"] == pytest.approx(-0.1)
    assert summary["team"]["mappo_minus_greedy_seeds_0_99"] == pytest.approx(-0.1 + 0.0495)
