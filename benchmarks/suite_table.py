"""One comparison over the target suite, so that conclusions do not rest on the patrol's eight
paths: ``python benchmarks/suite_table.py [--episodes 100] [--seed 0] [--controllers ...]
[--targets ...] [--workers N] [--json docs/suite.json]``.

Every controller runs episodes ``seed .. seed + episodes - 1`` (common random numbers) on each
target: ``patrol`` (the paper's 8 paths), ``patrol_random`` (a continuous start on the inner
box's perimeter, along it), ``constant_velocity``, ``waypoints``, ``zigzag`` and ``evasive``
(the shipped learned target), through ``baselines.evaluate.compare`` (no optimised-path row).
Writes the JSON (per target: the compare JSON, ``per_episode`` records included, without the
repeated config) and prints markdown tables to stdout: the settled error (metres) and the
collision rate, mean [95 % interval] per target, and the mean over targets with the interval
of that mean (``sqrt(sum se^2) / targets``, the targets' episodes being independent).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from baselines.evaluate import compare
from multiseek.metrics import Z_95

TARGETS = ("patrol", "patrol_random", "constant_velocity", "waypoints", "zigzag", "evasive")
CONTROLLERS = ("hover", "random", "circle", "greedy", "mpc", "dqn", "ddpg", "td3")
DEFAULT_JSON = Path(__file__).resolve().parent.parent / "docs" / "suite.json"


def _cell(mean: float | None, ci: list[float] | None, scale: float = 1.0) -> str:
    if mean is None:
        return "-"
    if ci is None:
        return f"{scale * mean:.2f}"
    return f"{scale * mean:.2f} [{scale * ci[0]:.2f}, {scale * ci[1]:.2f}]"


def markdown(data: dict[str, Any], metric: str, title: str, scale: float = 1.0) -> str:
    """A markdown table of ``metric`` (controllers x targets, and the mean over targets)."""
    targets = list(data["targets"])
    controllers = list(next(iter(data["targets"].values()))["results"])
    lines = [
        f"**{title}** ({data['episodes']} episodes per cell, seeds {data['seed']}.."
        f"{data['seed'] + data['episodes'] - 1}; mean [95 % CI])",
        "",
        "| controller | " + " | ".join(targets) + " | mean over targets |",
        "|---" * (len(targets) + 2) + "|",
    ]
    for name in controllers:
        cells, means, ses = [], [], []
        for target in targets:
            row = data["targets"][target]["results"][name]
            cells.append(_cell(row[metric], row[f"{metric}_ci95"], scale))
            means.append(row[metric])
            ses.append(row[f"{metric}_se"] or 0.0)
        pooled = sum(means) / len(means)
        half = Z_95 * math.sqrt(sum(se * se for se in ses)) / len(ses)
        cells.append(_cell(pooled, [pooled - half, pooled + half], scale))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    p.add_argument("--targets", default=",".join(TARGETS))
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--json", type=Path, default=DEFAULT_JSON)
    args = p.parse_args()
    if args.episodes < 2:
        p.error(f"--episodes must be at least 2 (intervals), got {args.episodes}")
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    unknown = sorted(set(targets) - set(TARGETS))
    if unknown:
        p.error(f"--targets: unknown {unknown}; the suite is {TARGETS}")
    data: dict[str, Any] = {
        "episodes": args.episodes,
        "seed": args.seed,
        "controllers": controllers,
        "targets": {},
        "wall_s": {},
    }
    for target in tqdm(targets, desc="suite", unit="target"):
        t0 = time.perf_counter()
        result = compare(
            controllers,
            episodes=args.episodes,
            seed=args.seed,
            target=target,
            workers=args.workers,
            floor=False,
            progress=True,
        )
        out = result.to_json()
        out.pop("config")
        out["config_target_motion"] = result.config.target_motion
        out["collision_weight"] = result.config.collision_weight
        data["targets"][target] = out
        data["wall_s"][target] = time.perf_counter() - t0
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(data, indent=1) + "\n")
    print(markdown(data, "tracking_error_settled", "Settled error (m), steps 26-100"))
    print()
    print(markdown(data, "collision_rate", "Collision steps (%)", scale=100.0))
    print()
    print(markdown(data, "paper_settled_error", "Paper's Table 2 metric (m)"))
    print()
    weights = {
        name: data["targets"][targets[0]]["results"][name]["trained_collision_weight"]
        for name in controllers
    }
    print(
        "Trained collision weight per row (None: not trained): "
        + ", ".join(f"{k} {v}" for k, v in weights.items())
    )
    print(f"wrote {args.json}; wall time per target (s): {data['wall_s']}")


if __name__ == "__main__":
    main()
