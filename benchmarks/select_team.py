"""Re-evaluate candidate team policies (``train-team`` snapshots, ``imitate-team`` output) on
more tuning episodes and rank them as ``train-team`` selects its best
(``torchrl_mappo.selection_order``: the settled error among those within the collision limit,
then the others penalised per unit of collision rate above it)::

    PYTHONPATH=$PWD python benchmarks/select_team.py runs/finetune/snapshots/iter10.pt \\
        runs/finetune/snapshots/iter100.pt --episodes 256 --seed 10000 --json /tmp/select.json

Each candidate flies one episode in each of ``--episodes`` batched envs of the default
scenario with the team's modes (seeds ``--seed`` + i), sampling its policy as the controller
``mappo`` does; ``--target-motions patrol,constant_velocity`` draws each episode's target
motion from the list (``ScenarioConfig.target_motions``; one name: that target only). Prints
a markdown table, best first.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from tqdm import tqdm

from multiseek.commands.common import name_list
from multiseek.integrations.torchrl_mappo import TeamConfig, evaluate_actor, selection_order
from multiseek.metrics import Z_95
from multiseek.policies import load_policy


def evaluate(
    paths: list[Path],
    episodes: int,
    seed: int,
    max_collision: float,
    target_motions: tuple[str, ...] = (),
) -> list[dict]:
    """Each candidate's figures on the same episodes, best first."""
    rows: list[dict[str, Any]] = []
    scenario = {"target_motions": target_motions} if target_motions else {}
    for path in tqdm(paths, desc="candidates"):
        n_seekers = int(load_policy(path)["env_config"]["n_seekers"])
        config = TeamConfig(n_seekers=n_seekers, scenario=scenario).eval_config()
        figures = evaluate_actor(path, config, episodes, seed)
        rows.append({"policy": str(path), **figures})
    return sorted(rows, key=lambda r: selection_order(r, max_collision))


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| policy | settled m (± 95 %) | collision % (± 95 %) |",
        "|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['policy']} | {r['tracking_error_settled']:.3f} ± "
            f"{Z_95 * r['tracking_error_settled_se']:.3f} | {100 * r['collision_rate']:.2f} ± "
            f"{100 * Z_95 * r['collision_rate_se']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=256)
    parser.add_argument("--seed", type=int, default=10_000, help="tuning seeds: 10,000 and up")
    parser.add_argument("--max-collision", type=float, default=TeamConfig().max_collision)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument(
        "--target-motions", type=name_list, default=(), help="comma list (default: the patrol)"
    )
    args = parser.parse_args()
    if args.seed < 10_000:
        raise ValueError(f"--seed must be a tuning seed (10,000 and up), got {args.seed}")
    rows = evaluate(
        args.policies, args.episodes, args.seed, args.max_collision, args.target_motions
    )
    if args.json is not None:
        payload = {
            "episodes": args.episodes,
            "seed": args.seed,
            "target_motions": list(args.target_motions),
            "rows": rows,
        }
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
