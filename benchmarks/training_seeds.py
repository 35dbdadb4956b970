"""What training on a few evaluation episodes did to the figures (docs/training_seeds.md).

Until 2026-12-24 every trainer began each training sub-env on an evaluation seed (SB3 run
``S``: seeds ``S..S+7``; ``train-team``: seeds 0-127). Three checks, each against a controller
that learns nothing, so that the episodes' own difficulty cancels:

    python benchmarks/training_seeds.py \\
        --before benchmarks/results/training_seeds/learned_seeds_before.json \\
        --after docs/learned_seeds.json --circle docs/compare_patrol.json \\
        --team docs/compare_team2.json \\
        --team-heldout benchmarks/results/training_seeds/team2_seeds200.json \\
        --json benchmarks/results/training_seeds/summary.json

1. ``seen``: each SB3 run before the mend, its settled error minus circle's on the 8 evaluation
   episodes its training began on, against the same on its other 92 (a difference of
   differences, Welch 95 % interval over episodes, all runs of an algorithm pooled).
2. ``retrained``: each algorithm's mean over its three training seeds after the mend minus
   before (Welch 95 % interval over the training seeds).
3. ``team``: ``mappo`` minus ``greedy`` (two seekers) per episode on the evaluation seeds 0-99,
   which its training began on, against the same on seeds 200-299, which it never saw.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from _common import welch_interval

METRIC = "tracking_error_settled"
SUB_ENVS = 8  # the vector env of every SB3 run in runs/learned_seeds


def _per_episode(rows: list[dict[str, Any]]) -> dict[int, float]:
    return {int(r["seed"]): float(r[METRIC]) for r in rows}


def welch(a: np.ndarray, b: np.ndarray) -> dict[str, Any]:
    """Mean of ``a`` minus mean of ``b`` with its Welch 95 % interval."""
    diff, low, high = welch_interval(a, b)
    return {"diff": diff, "ci95": [low, high], "n_a": len(a), "n_b": len(b)}


def seen_check(before: dict[str, Any], circle: dict[int, float]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for algo, runs in before["runs"].items():
        seen, unseen = [], []
        for seed, run in runs.items():
            s = int(seed)
            for episode, error in _per_episode(run["per_episode"]).items():
                gap = error - circle[episode]
                (seen if s <= episode < s + SUB_ENVS else unseen).append(gap)
        out[algo] = welch(np.array(seen), np.array(unseen))
    return out


def retrained_check(before: dict[str, Any], after: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for algo in after["algorithms"]:
        a = np.array(after["algorithms"][algo][f"{METRIC}_per_seed"])
        b = np.array(before["algorithms"][algo][f"{METRIC}_per_seed"])
        out[algo] = {
            "before": float(b.mean()),
            "after": float(a.mean()),
            "before_per_seed": b.tolist(),
            "after_per_seed": a.tolist(),
            **welch(a, b),
        }
    return out


def team_check(team: dict[str, Any], heldout: dict[str, Any]) -> dict[str, Any]:
    def gaps(result: dict[str, Any]) -> np.ndarray:
        learned = _per_episode(result["results"]["mappo"]["per_episode"])
        planner = _per_episode(result["results"]["greedy"]["per_episode"])
        return np.array([learned[k] - planner[k] for k in sorted(learned)])

    seen, unseen = gaps(team), gaps(heldout)
    return {
        "mappo_minus_greedy_seeds_0_99": float(seen.mean()),
        "mappo_minus_greedy_seeds_200_299": float(unseen.mean()),
        **welch(seen, unseen),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", required=True)
    p.add_argument("--after", required=True)
    p.add_argument("--circle", required=True)
    p.add_argument("--team", required=True)
    p.add_argument("--team-heldout", required=True)
    p.add_argument("--json", required=True)
    args = p.parse_args()

    def load(path: str) -> dict[str, Any]:
        return dict(json.loads(Path(path).read_text()))

    before, after = load(args.before), load(args.after)
    circle = _per_episode(load(args.circle)["results"]["circle"]["per_episode"])
    checks = {
        "seen": seen_check(before, circle),
        "retrained": retrained_check(before, after),
        "team": {"mappo - greedy": team_check(load(args.team), load(args.team_heldout))},
    }
    summary = {"metric": METRIC, **checks, "team": checks["team"]["mappo - greedy"]}
    Path(args.json).write_text(json.dumps(summary, indent=2) + "\n")
    for name, rows in checks.items():
        for key, row in rows.items():
            lo, hi = row["ci95"]
            print(f"{name:10s} {key:15s} {row['diff']:+.3f} m [{lo:+.3f}, {hi:+.3f}]")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
