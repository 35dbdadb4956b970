"""Shielded controllers against the plain ones on the same episodes: settled error, collision
steps, the worst episode's collision share.

    PYTHONPATH=$PWD python benchmarks/shield/run.py --controller greedy --n-seekers 2 \
        --target constant_velocity --seeds 10000-10099 --margin 2 --spread-max 5 --out FILE
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from shield import Shielded

from baselines.evaluate import build_controller
from baselines.render_episode import scenario
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout


def seeds_of(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", required=True)
    ap.add_argument("--n-seekers", type=int, default=1)
    ap.add_argument("--target", default="constant_velocity")
    ap.add_argument("--action-mode", default="discrete")
    ap.add_argument("--seeds", required=True)
    ap.add_argument("--margin", type=float, default=2.0)
    ap.add_argument("--spread-max", type=float, default=5.0)
    ap.add_argument("--plain", action="store_true", help="the unshielded controller")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    config = scenario(args.target, args.n_seekers, action_mode=args.action_mode)
    env = MultiSeekEnv(config=config)
    inner = build_controller(args.controller, config)
    pol = inner if args.plain else Shielded(inner, args.margin, args.spread_max)
    policies = {a: pol for a in env.possible_agents if a not in env.targets}
    rows = []
    t0 = time.perf_counter()
    for seed in tqdm(seeds_of(args.seeds), leave=False):
        ep = rollout(env, policies, seed=seed)
        m = ep.metrics
        rows.append(
            {
                "seed": seed,
                "settled": float(m["tracking_error_settled"]),
                "collision": float(m["collision_rate"]),
            }
        )
    coll = np.array([r["collision"] for r in rows])
    err = np.array([r["settled"] for r in rows])
    worst = int(np.argmax(coll))
    summary = {
        "controller": args.controller,
        "shield": None if args.plain else {"margin": args.margin, "spread_max": args.spread_max},
        "n_seekers": args.n_seekers,
        "target": args.target,
        "action_mode": args.action_mode,
        "settled_m": float(err.mean()),
        "collision_pct": 100 * float(coll.mean()),
        "worst_pct": 100 * float(coll[worst]),
        "worst_seed": rows[worst]["seed"],
        "over5": int((coll > 0.05).sum()),
        "overrides": getattr(pol, "overrides", 0),
        "wall_s": time.perf_counter() - t0,
        "per_episode": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "per_episode"}))


if __name__ == "__main__":
    main()
