"""Evaluation of a co-trained pair (``multiseek train-team --co-train-target``): the seekers
against the scripted patrol target and against the co-trained learned target, on the same
evaluation seeds (0-99 by default), two seekers, the default scenario otherwise (discrete
actions, the default filter at 2,000 particles; ``learned_target=True`` for the learned one).

Rows: each seeker controller (``circle``, ``greedy``, ``mpc``, the shipped ``mappo`` team and
the co-trained team, ``cotrained``) against each target: settled tracking error (mean and
95 % interval, metres), collision steps (%), the worst episode's collision share (%), and
the paired difference learned minus patrol of the settled error over the same seeds (mean
and 95 % interval). JSON to ``--json``, a markdown table to stdout, a progress bar::

    PYTHONPATH=$PWD python benchmarks/cotrain_eval.py --team runs/cotrain/team.pt \\
        --seeds 0-99 --workers 2 --json benchmarks/results/cotrain_eval.json
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import _common
from _common import difference_cell, paired_difference, play, safety_row, safety_table
from tqdm import tqdm

from baselines.base import make
from baselines.mappo import MappoSeeker, MappoTarget
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv

CONTROLLERS = ("circle", "greedy", "mpc", "mappo", "cotrained")
TARGETS = ("patrol", "learned")


def run(task: tuple[str, str, str, str, list[int]]) -> dict[str, Any]:
    """The episodes ``seeds`` of ``controller`` against ``target`` (``patrol`` or
    ``learned``); ``team``: the co-trained team's policy file, ``target_path`` its target's."""
    controller, target, team, target_path, seeds = task
    import torch

    torch.set_num_threads(1)  # one thread per worker: the workers fill the cores
    config = ScenarioConfig(n_seekers=2, learned_target=target == "learned")
    env = MultiSeekEnv(config=config)
    seeker = (
        MappoSeeker(config, seed=0, path=team)
        if controller == "cotrained"
        else make(controller, config, seed=0)
    )
    policies: dict[str, Any] = dict.fromkeys(env.seekers, seeker)
    if target == "learned":
        policies |= dict.fromkeys(env.targets, MappoTarget(config, target_path, seed=0))
    episodes = play(env, policies, seeds)
    return {"controller": controller, "target": target, "episodes": episodes}


def summarize(rows: dict[tuple[str, str], list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """A row per (controller, target): ``safety_row``'s figures, and on the learned
    target's rows the paired difference to the same controller's patrol episodes."""
    out = []
    for (controller, target), episodes in rows.items():
        episodes = sorted(episodes, key=lambda e: e["seed"])
        settled = [e["settled_m"] for e in episodes]
        row: dict[str, Any] = {
            "controller": controller,
            "target": target,
            "episodes": len(episodes),
            **safety_row(episodes),
            "per_episode_settled_m": settled,
        }
        if target == "learned" and (controller, "patrol") in rows:
            base = sorted(rows[(controller, "patrol")], key=lambda e: e["seed"])
            row["diff_to_patrol_m"], row["diff_ci95"] = paired_difference(
                settled, [e["settled_m"] for e in base]
            )
        out.append(row)
    return out


def markdown(rows: list[dict[str, Any]]) -> str:
    cells = [
        ([r["controller"], r["target"]], r, [difference_cell(r, "diff_to_patrol_m", 2)])
        for r in rows
    ]
    return safety_table(["seekers (2)", "target"], ["learned - patrol (m)"], cells, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--team", type=Path, required=True, help="the co-trained team (.pt)")
    parser.add_argument("--target", type=Path, default=None, help="default: <team stem>.target.pt")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument(
        "--seeds", type=_common.seed_range, default="0-99", help="first-last, inclusive"
    )
    parser.add_argument("--chunk", type=int, default=10, help="episodes per task")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/cotrain_eval.json"))
    args = parser.parse_args()
    target_path = args.target or args.team.with_name(args.team.stem + ".target.pt")
    first, last = args.seeds.start, args.seeds.stop - 1
    seeds = list(args.seeds)
    chunks = [seeds[i : i + args.chunk] for i in range(0, len(seeds), args.chunk)]
    tasks = [
        (c, t, str(args.team), str(target_path), chunk)
        for c in args.controllers.split(",")
        for t in TARGETS
        for chunk in chunks
    ]
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for out in tqdm(pool.map(run, tasks), total=len(tasks), desc="co-trained pair"):
            rows.setdefault((out["controller"], out["target"]), []).extend(out["episodes"])
    summary = summarize(rows)
    payload = {
        "team": str(args.team),
        "target": str(target_path),
        "seeds": [first, last],
        "rows": summary,
    }
    args.json.write_text(json.dumps(payload, indent=1) + "\n")
    print(markdown(summary))


if __name__ == "__main__":
    main()
