"""Where the shipped evasive target flies against circle (multiseek/models/EVASIVE.md, "What it
learned"): per episode, its start, the area corner nearest its last position, the first step
it is within 2 m of that corner (Chebyshev distance), the share of the settled steps (26-100)
it spends there, how far from the corner it strays after step 30, and circle's settled error.

    python benchmarks/evasive_probe.py --seeds 0-19
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
from _common import seed_range

from baselines.base import make
from baselines.evasive import evasive_config, load_evasive_target
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

NEAR = 2.0  # metres: "in the corner"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=seed_range, default=range(0, 20))
    args = parser.parse_args()
    config = evasive_config()
    area = config.area_size
    target = load_evasive_target(config)
    print(
        "| seed | start [n, e] (m) | corner | in it from step | settled steps in it | "
        "farthest after step 30 (m) | circle settled (m) |"
    )
    print("|---:|---|---|---:|---:|---:|---:|")
    for seed in args.seeds:
        env = MultiSeekEnv(config=config)
        policies: dict[str, Any] = dict.fromkeys(env.seekers, make("circle", config, seed=seed))
        policies.update(dict.fromkeys(env.targets, target))
        episode = rollout(env, policies, seed=seed, record=True)
        path = np.asarray(episode.targets).reshape(len(episode.targets), -1)[:, :2]
        corner = np.where(path[-1] < area / 2, 0.0, area)
        gap = np.abs(path - corner).max(axis=1)
        inside = np.flatnonzero(gap < NEAR)
        first = "never" if len(inside) == 0 else str(int(inside[0]))
        share = float((gap[config.settle_steps + 1 :] < NEAR).mean())
        print(
            f"| {seed} | {path[0].round(1).tolist()} | {corner.tolist()} | {first} | "
            f"{100 * share:.0f} % | {gap[30:].max():.1f} | "
            f"{episode.metrics['tracking_error_settled']:.2f} |"
        )
        env.close()


if __name__ == "__main__":
    main()
