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
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from _common import play, safety_row, safety_table
from tqdm import tqdm

from baselines.render_episode import scenario, target_policies
from baselines.simple import Circle
from multiseek.env import MultiSeekEnv

FIRST_SEED = 10_000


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
    episodes = play(env, policies, range(FIRST_SEED, FIRST_SEED + count))
    return {
        "n_seekers": n_seekers,
        "target": target,
        "escape_margin": margin,
        **safety_row(episodes),
        "separation_violation_pct": 100 * float(np.mean([e["separation_rate"] for e in episodes])),
        "per_episode_settled_m": [e["settled_m"] for e in episodes],
        "per_episode_collision_rate": [e["collision_rate"] for e in episodes],
    }


def markdown(rows: list[dict[str, Any]]) -> str:
    cells = [
        (
            [str(r["n_seekers"]), r["target"], _margin(r["escape_margin"])],
            r,
            [f"{r['separation_violation_pct']:.2f}"],
        )
        for r in rows
    ]
    return safety_table(["S", "target", "escape margin (m)"], ["sep. viol. %"], cells, 3)


def _margin(margin: float | None) -> str:
    return "off" if margin is None else f"{margin:g}"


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
