"""Evaluate seekers on the compare episodes (seeds ``seed + k``, patrol target) with the
shared rollout loop, and store each shipped model's figures in its sidecar JSON.

    python benchmarks/eval_learned.py --controllers hover,circle,dqn,ddpg,td3 --episodes 100 \
        --json multiseek/models/eval.json --update-sidecars
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from baselines import learned
from baselines.base import make
from multiseek.commands.common import print_table
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import summarize_episodes
from multiseek.rollout import rollout


def evaluate(name: str, config: ScenarioConfig, episodes: int, seed: int) -> dict[str, Any]:
    """Mean SPEC 4 metrics of controller ``name`` (registry) over ``episodes`` episodes,
    plus the median decision time (ms)."""
    env = MultiSeekEnv(config=config)
    ctrl = make(name, config, seed=seed)
    rows, ms = [], []
    for k in range(episodes):
        ep = rollout(env, {a: ctrl for a in env.possible_agents}, seed=seed + k)
        rows.append(ep.metrics)
        ms.extend(ep.decision_ms)
    out = summarize_episodes(rows).mean_row()
    out["decision_ms"] = float(np.median(ms))
    return out


def main() -> None:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--controllers", default="hover,circle,dqn,ddpg,td3")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--action-mode", default="discrete", help="the env's action mode")
    p.add_argument("--json")
    p.add_argument("--update-sidecars", action="store_true")
    args = p.parse_args()
    config = ScenarioConfig(action_mode=args.action_mode)
    results: dict[str, Any] = {}
    for name in args.controllers.split(","):
        t0 = time.time()
        results[name] = evaluate(name, config, args.episodes, args.seed)
        print(f"{name}: {results[name]} ({time.time() - t0:.0f} s)", flush=True)
    cols = ["tracking_error", "tracking_error_settled", "collision_rate", "average_cost"]
    cols += ["time_to_localize", "decision_ms"]
    print_table(
        f"{args.episodes} episodes, seeds {args.seed}..{args.seed + args.episodes - 1}, "
        f"{config.target_motion} target, env action_mode {config.action_mode}",
        ["controller", *cols],
        [(n, *(r[c] for c in cols)) for n, r in results.items()],
    )
    data = {
        "episodes": args.episodes,
        "seed": args.seed,
        "target": config.target_motion,
        "config": config.to_dict(),
        "results": results,
    }
    if args.json:
        with open(args.json, "w") as f:
            json.dump(data, f, indent=2)
            f.write("\n")
    if args.update_sidecars:
        for name in results:
            if name in learned.ALGOS:
                side = learned.sidecar_path(learned.MODELS_DIR / f"{name}.zip")
                meta = json.loads(side.read_text())
                meta["compare_eval"] = {
                    "episodes": args.episodes,
                    "seeds": f"{args.seed}..{args.seed + args.episodes - 1}",
                    "env_action_mode": config.action_mode,
                    **results[name],
                }
                side.write_text(json.dumps(meta, indent=2) + "\n")


if __name__ == "__main__":
    main()
