"""Variants of one controller's constructor settings on the same episodes: settled tracking
error (mean and 95 % interval, metres), collision steps (%), the worst episode's collision
share (%) and the paired difference of the settled error to the first variant, for one team
size and target motion. For studies on the tuning seeds (10,000 and up by default)::

    PYTHONPATH=$PWD python benchmarks/controller_variants.py --controller mpc --n-seekers 2 \\
        --target constant_velocity --variants '{"default": {}, "scale2": \\
        {"uncertainty_scale": 2.0}}' --seeds 10000-10099 --workers 2 --json /tmp/mpc.json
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

from baselines.base import make
from baselines.render_episode import scenario, target_policies
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

T95 = 1.959963984540054  # two-sided 95 % normal quantile


def run(task: tuple[str, str, dict[str, Any], int, str, list[int]]) -> dict[str, Any]:
    """The episodes ``seeds`` of ``controller`` built with ``settings`` (a variant named
    ``name``), ``n_seekers`` seekers against ``target``."""
    controller, name, settings, n_seekers, target, seeds = task
    config = scenario(target, n_seekers)
    env = MultiSeekEnv(config=config)
    policy = make(controller, config, seed=0, **settings)
    policies = dict.fromkeys(env.seekers, policy) | target_policies(env, target)
    episodes = []
    for seed in seeds:
        metrics = rollout(env, policies, seed=seed).metrics
        episodes.append(
            {
                "seed": seed,
                "settled_m": float(metrics["tracking_error_settled"]),
                "collision_rate": float(metrics["collision_rate"]),
            }
        )
    return {"variant": name, "episodes": episodes}


def summarize(runs: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """A row per variant (in the given order), paired against the first."""
    rows: list[dict[str, Any]] = []
    first: np.ndarray | None = None
    for name, episodes in runs.items():
        episodes = sorted(episodes, key=lambda e: e["seed"])
        e = np.array([x["settled_m"] for x in episodes])
        c = np.array([x["collision_rate"] for x in episodes])
        row: dict[str, Any] = {
            "variant": name,
            "episodes": len(e),
            "settled_m": float(e.mean()),
            "settled_ci95": float(T95 * e.std(ddof=1) / math.sqrt(len(e))),
            "collision_pct": 100 * float(c.mean()),
            "worst_episode_collision_pct": 100 * float(c.max()),
        }
        if first is None:
            first = e
        else:
            d = e - first
            row["diff_m"] = float(d.mean())
            row["diff_ci95"] = float(T95 * d.std(ddof=1) / math.sqrt(len(d)))
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| variant | settled m (95 % CI) | collision % | worst ep. coll. % | paired diff (m) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        diff = f"{r['diff_m']:+.3f} ± {r['diff_ci95']:.3f}" if "diff_m" in r else ""
        lines.append(
            f"| {r['variant']} | {r['settled_m']:.3f} ± {r['settled_ci95']:.3f} | "
            f"{r['collision_pct']:.2f} | {r['worst_episode_collision_pct']:.1f} | {diff} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", required=True)
    parser.add_argument("--variants", required=True, help="JSON {name: constructor settings}")
    parser.add_argument("--n-seekers", type=int, default=1)
    parser.add_argument("--target", default="patrol")
    parser.add_argument("--seeds", default="10000-10099", help="first-last, inclusive")
    parser.add_argument("--chunk", type=int, default=10, help="episodes per task")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    variants: dict[str, dict[str, Any]] = json.loads(args.variants)
    first, last = (int(x) for x in args.seeds.split("-"))
    seeds = list(range(first, last + 1))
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
            "variants": variants,
            "rows": rows,
        }
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
