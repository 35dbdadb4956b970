"""Markdown tables of the shipped models (``multiseek/models/*.json``) and of evaluation JSONs
(``benchmarks/eval_learned.py --json``) for the models' README: ``models_table.py EVAL.json...``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

MODELS = Path(__file__).resolve().parent.parent / "multiseek" / "models"


def main() -> None:
    evals = [json.loads(Path(p).read_text()) for p in sys.argv[1:]]
    print(
        "| model | preset | obs / actions | collision_weight | seed | timesteps | wall time | "
        "steps/s | best at |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for algo in ("dqn", "ddpg", "td3"):
        side = MODELS / f"{algo}.json"
        if not side.is_file():
            continue
        m = json.loads(side.read_text())
        c = m["config"]
        print(
            f"| {algo} | {m['preset']} | {c['obs_mode']} / {c['action_mode']} | "
            f"{c['collision_weight']:g} | {m['seed']} | {m['timesteps']} | "
            f"{m['wall_time_s'] / 60:.1f} min | {m['steps_per_s']:.0f} | {m['best_at']} |"
        )
    print()
    for algo in ("dqn", "ddpg", "td3"):
        side = MODELS / f"{algo}.json"
        if side.is_file():
            print(f"- `{algo}`: `{json.loads(side.read_text())['command']}`")
    print()
    for data in evals:
        res = data["results"]
        last = data["seed"] + data["episodes"] - 1
        print(
            f"{data['episodes']} episodes, seeds {data['seed']}..{last}, "
            f"{data['target']} target, env action_mode {data['config']['action_mode']}:"
        )
        print()
        print(
            "| controller | tracking error (m) | settled (m) | collisions (%) | average cost | "
            "time to localise (steps) | localised (%) | decision (ms) |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for name, r in res.items():
            ttl = "-" if r["time_to_localize"] is None else f"{r['time_to_localize']:.1f}"
            print(
                f"| {name} | {r['tracking_error']:.2f} | {r['tracking_error_settled']:.2f} | "
                f"{100 * r['collision_rate']:.1f} | {r['average_cost']:.3f} | {ttl} | "
                f"{100 * r['localized']:.0f} | {r['decision_ms']:.3f} |"
            )
        print()


if __name__ == "__main__":
    main()
