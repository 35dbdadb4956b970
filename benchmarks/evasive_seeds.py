"""The evasive target over training seeds: which one to ship, chosen on tuning seeds, and all of
them on the evaluation seeds (multiseek/models/EVASIVE.md).

Each model is a ``multiseek train-target --seeker circle --timesteps 60000 --seed S`` run. The
circle seeker flies against each on the tuning episodes (seeds 10,000-10,099 by default) and the
most evasive (circle's largest mean settled error there) is the one to ship; then every model is
measured on the evaluation episodes (seeds 0-99), so the figure of the shipped one is not the
figure it was chosen on.

    python benchmarks/evasive_seeds.py --models seed0=PATH0 seed1=PATH1 seed2=PATH2 \\
        --json benchmarks/results/evasive_seeds/summary.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from _common import seed_range

from baselines.evasive import TargetPolicy, evaluate, evasive_config, load_target, named_seeker
from multiseek.benchmark import machine


def measure(target: TargetPolicy, seeds: range) -> dict[str, Any]:
    """Circle's mean SPEC 4 metrics (with 95 % intervals) against ``target`` over ``seeds``."""
    config = evasive_config()
    return evaluate(
        named_seeker("circle", config).factory,
        config,
        target,
        len(seeds),
        seeds.start,
        progress=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", required=True, help="NAME=PATH of each target zip")
    parser.add_argument("--tuning-seeds", type=seed_range, default=range(10_000, 10_100))
    parser.add_argument("--seeds", type=seed_range, default=range(0, 100))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    models = dict(item.split("=", 1) for item in args.models)
    start = time.perf_counter()
    rows: dict[str, dict[str, Any]] = {}
    for name, path in models.items():
        target = load_target(path, evasive_config())  # the model and its sidecar, once
        rows[name] = {
            "path": path,
            "training_seed": target.meta.get("seed"),
            "wall_time_s": target.meta.get("wall_time_s"),
            "tuning": measure(target, args.tuning_seeds),
            "evaluation": measure(target, args.seeds),
        }
    chosen = max(rows, key=lambda n: rows[n]["tuning"]["tracking_error_settled"])
    print("| model | circle settled, tuning seeds (m) | circle settled, evaluation seeds (m) |")
    print("|---|---:|---:|")
    for name, row in rows.items():
        cells = []
        for part in ("tuning", "evaluation"):
            m = row[part]
            low, high = m["tracking_error_settled_ci95"]
            cells.append(f"{m['tracking_error_settled']:.2f} [{low:.2f}, {high:.2f}]")
        mark = " (chosen)" if name == chosen else ""
        print(f"| {name}{mark} | {cells[0]} | {cells[1]} |")
    record = {
        "command": "python benchmarks/evasive_seeds.py "
        + " ".join(f"{k}={v}" for k, v in models.items()),
        "tuning_seeds": f"{args.tuning_seeds.start}-{args.tuning_seeds.stop - 1}",
        "evaluation_seeds": f"{args.seeds.start}-{args.seeds.stop - 1}",
        "rule": "the largest circle settled error on the tuning seeds",
        "chosen": chosen,
        "models": rows,
        "seconds": round(time.perf_counter() - start, 1),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": machine(),
    }
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
