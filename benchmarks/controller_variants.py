"""Variants of one controller's constructor settings on the same episodes: settled tracking
error (mean and 95 % interval, metres), collision steps (%), the worst episode's collision
share (%) and the paired difference of the settled error to the first variant, for one team
size and target motion. A variant's ``"config"`` entry, if any, is a dict of scenario fields
(``ScenarioConfig``) for that variant's episodes, e.g. ``{"config": {"n_particles": 10000}}``;
its ``"controller"`` entry, if any, runs another controller (``"mappo+shield"``) in its place.
For studies on the tuning seeds (10,000 and up by default)::

    PYTHONPATH=$PWD python benchmarks/controller_variants.py --controller mpc --n-seekers 2 \\
        --target constant_velocity --variants '{"default": {}, "scale2": \\
        {"uncertainty_scale": 2.0}}' --seeds 10000-10099 --workers 2 --json /tmp/mpc.json

``--start-within D`` keeps only the seeds of the range whose target starts within ``D`` metres
of a seeker (a property of the scenario's draw, known before any controller acts: the
episodes that a rule for a start inside the safe distance is for).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import _common
from _common import LOST_M, difference_cell, paired_difference, play, safety_row, safety_table
from tqdm import tqdm

from baselines.base import make
from baselines.render_episode import scenario, target_policies
from multiseek.env import MultiSeekEnv


def run(task: tuple[str, str, dict[str, Any], int, str, list[int]]) -> dict[str, Any]:
    """The episodes ``seeds`` of ``controller`` built with ``settings`` (a variant named
    ``name``; its ``"config"`` entry overrides scenario fields), ``n_seekers`` seekers against
    ``target``."""
    controller, name, settings, n_seekers, target, seeds = task
    settings = dict(settings)
    config = scenario(target, n_seekers, **settings.pop("config", {}))
    env = MultiSeekEnv(config=config)
    policy = make(settings.pop("controller", controller), config, seed=0, **settings)
    policies = dict.fromkeys(env.seekers, policy) | target_policies(env, target)
    episodes = play(env, policies, seeds)
    return {"variant": name, "episodes": episodes}


def seeds_starting_within(
    target: str, n_seekers: int, seeds: list[int], distance: float
) -> list[int]:
    """The ``seeds`` whose episode (``n_seekers`` seekers, ``target``) starts with a target
    within ``distance`` metres of a seeker."""
    env = MultiSeekEnv(config=scenario(target, n_seekers))
    kept = []
    for seed in seeds:
        env.reset(seed=seed)
        if float(env.simulator.true_distance[0].min()) < distance:
            kept.append(seed)
    return kept


def summarize(runs: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """A row per variant (in the given order): ``safety_row``'s figures and, after the
    first, the paired difference of the settled error to the first."""
    rows: list[dict[str, Any]] = []
    first: list[float] | None = None
    for name, episodes in runs.items():
        episodes = sorted(episodes, key=lambda e: e["seed"])
        settled = [e["settled_m"] for e in episodes]
        row: dict[str, Any] = {"variant": name, "episodes": len(episodes), **safety_row(episodes)}
        row["lost_episodes"] = int(sum(s > LOST_M for s in settled))
        worst = max(episodes, key=lambda e: e["collision_rate"])
        row["worst_episode_seed"] = worst["seed"]
        if first is None:
            first = settled
        else:
            row["diff_m"], row["diff_ci95"] = paired_difference(settled, first)
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    cells = [
        ([r["variant"]], r, [str(r["lost_episodes"]), difference_cell(r, "diff_m", 3)])
        for r in rows
    ]
    return safety_table(["variant"], ["lost", "paired diff (m)"], cells, 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", required=True)
    parser.add_argument("--variants", required=True, help="JSON {name: constructor settings}")
    parser.add_argument("--n-seekers", type=int, default=1)
    parser.add_argument("--target", default="patrol")
    parser.add_argument(
        "--seeds", type=_common.seed_range, default="10000-10099", help="first-last, inclusive"
    )
    parser.add_argument(
        "--start-within",
        type=float,
        default=None,
        help="metres: only the seeds whose target starts this near a seeker",
    )
    parser.add_argument("--chunk", type=int, default=10, help="episodes per task")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    variants: dict[str, dict[str, Any]] = json.loads(args.variants)
    first, last = args.seeds.start, args.seeds.stop - 1
    seeds = list(args.seeds)
    if args.start_within is not None:
        seeds = seeds_starting_within(args.target, args.n_seekers, seeds, args.start_within)
        print(f"{len(seeds)} seeds start within {args.start_within:g} m: {seeds}")
    chunks = [seeds[i : i + args.chunk] for i in range(0, len(seeds), args.chunk)]
    tasks = [
        (args.controller, name, settings, args.n_seekers, args.target, chunk)
        for name, settings in variants.items()
        for chunk in chunks
    ]
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in variants}
    with ProcessPoolExecutor(args.workers) as pool:
        for out in tqdm(pool.map(run, tasks), total=len(tasks), desc=args.controller):
            runs[out["variant"]].extend(out["episodes"])
    rows = summarize(runs)
    if args.json is not None:
        payload = {
            "controller": args.controller,
            "n_seekers": args.n_seekers,
            "target": args.target,
            "seeds": [first, last],
            "start_within_m": args.start_within,
            "episode_seeds": seeds,
            "variants": variants,
            "rows": rows,
            "per_episode": {
                name: sorted(episodes, key=lambda e: e["seed"]) for name, episodes in runs.items()
            },
        }
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
