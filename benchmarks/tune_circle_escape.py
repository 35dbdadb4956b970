"""Tuning of circle's escape rule (issue 16, docs/team.md): the settled error and collision
steps of ``circle`` teams for each ``escape_margin`` (metres beyond ``safe_distance``; ``off``:
the rule disabled), on the tuning seeds (10,000 and up, never the evaluation seeds 0-99).

Each row is one (team size, target, margin) over the same episodes: settled tracking error
(mean and 95 % interval, metres), collision steps (% of steps with a seeker within
``safe_distance`` of the true target), the worst episode's collision share (%) and the
separation violations (% of steps with two seekers under 5 m apart). JSON to
``--json``, a markdown table to stdout, a progress bar meanwhile::

    PYTHONPATH=$PWD python benchmarks/tune_circle_escape.py --seekers 1,2,3,4 \\
        --margins off,2,3,5,8 --seeds 100 --workers 2 --json docs/circle_escape.json
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from baselines.render_episode import scenario, target_policies
from baselines.simple import Circle
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

FIRST_SEED = 10_000
T95 = 1.959963984540054  # two-sided 95 % normal quantile


def run(task: tuple[float | None, int, str, int]) -> dict[str, Any]:
    """The episodes of one row: ``(margin, team size, target, episodes)``; margin None is
    the rule disabled (a team size no team reaches)."""
    margin, n_seekers, target, count = task
    config = scenario(target, n_seekers)
    env = MultiSeekEnv(config=config)
    if margin is None:
        policy = Circle(config, seed=0, escape_team_size=n_seekers + 1)
    else:
        policy = Circle(config, seed=0, escape_margin=margin, escape_team_size=1)
    policies = {a: policy for a in env.possible_agents if a not in env.targets}
    policies |= target_policies(env, target)
    errors, collisions, separations = [], [], []
    for seed in range(FIRST_SEED, FIRST_SEED + count):
        metrics = rollout(env, policies, seed=seed).metrics
        errors.append(float(metrics["tracking_error_settled"]))
        collisions.append(float(metrics["collision_rate"]))
        separations.append(float(metrics["seeker_separation_violations"]))
    e, c = np.array(errors), np.array(collisions)
    return {
        "n_seekers": n_seekers,
        "target": target,
        "escape_margin": margin,
        "settled_m": float(e.mean()),
        "settled_ci95": float(T95 * e.std(ddof=1) / math.sqrt(len(e))),
        "collision_pct": 100 * float(c.mean()),
        "worst_episode_collision_pct": 100 * float(c.max()),
        "separation_violation_pct": 100 * float(np.mean(separations)),
        "per_episode_settled_m": errors,
        "per_episode_collision_rate": collisions,
    }


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| S | target | escape margin (m) | settled m (95 % CI) | collision % | worst ep. coll. % "
        "| sep. viol. % |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        margin = "off" if r["escape_margin"] is None else f"{r['escape_margin']:g}"
        lines.append(
            f"| {r['n_seekers']} | {r['target']} | {margin} | {r['settled_m']:.3f} ± "
            f"{r['settled_ci95']:.3f} | {r['collision_pct']:.2f} | "
            f"{r['worst_episode_collision_pct']:.1f} | {r['separation_violation_pct']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seekers", default="1,2,3,4", help="team sizes")
    parser.add_argument("--targets", default="patrol,constant_velocity")
    parser.add_argument("--margins", default="off,2,3,5,8", help="metres, or off")
    parser.add_argument("--seeds", type=int, default=100, help="episodes from seed 10,000")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=Path("docs/circle_escape.json"))
    args = parser.parse_args()
    margins = [None if m == "off" else float(m) for m in args.margins.split(",")]
    tasks = [
        (margin, int(s), target, args.seeds)
        for s in args.seekers.split(",")
        for target in args.targets.split(",")
        for margin in margins
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(tqdm(pool.map(run, tasks), total=len(tasks), desc="circle escape"))
    payload = {"seeds": [FIRST_SEED, FIRST_SEED + args.seeds - 1], "rows": rows}
    args.json.write_text(json.dumps(payload, indent=1) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
