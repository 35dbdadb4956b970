"""The team table (issue 16): controllers against the number of seekers ``S``.

For each controller, target motion and team size it plays the evaluation episodes (seeds
``--seeds``, default 0-99) through ``multiseek.rollout`` and reports, per row: the settled
tracking error (mean and 95 % interval, metres), the collision steps (% of steps with a seeker
within ``safe_distance`` of the true target), the worst episode's collision share (%), the lost
episodes (settled error over ``LOST_M`` = 10 m), the separation violations (% of steps with two
seekers under 5 m apart), the median decision time (ms per seeker per step: a joint planner
plans once per step for the team, so a step's time is the sum of its seekers' calls over
``S``) and the solver fallbacks (controllers with a ``fallbacks`` counter, e.g. mpc). A team
size a controller cannot run (e.g. a learned model trained for another ``S``) is a row with
its reason.

Writes the rows as JSON (``--json``, default ``docs/team.json``), the plot of the settled error
against ``S`` (``--png``, default ``docs/team.png``, one panel per target) and prints the table
as markdown, with whether each row meets the issue's targets (``TARGETS``)::

    PYTHONPATH=$PWD python benchmarks/team_table.py --controllers circle,greedy,mpc \\
        --targets patrol,constant_velocity --seekers 1,2,3,4 --seeds 0-99 --workers 8

Tuning is done on seeds 10000 and up; the evaluation seeds are 0-99.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
from _common import LOST_M, seed_list, step_ms_per_seeker

from baselines.evaluate import build_controller
from baselines.render_episode import scenario, target_policies
from multiseek.benchmark import machine
from multiseek.config import ACTION_MODES
from multiseek.env import MultiSeekEnv
from multiseek.metrics import summarize_episodes
from multiseek.rollout import rollout

#: an episode whose settled error (m) is over this lost the target
#: the issue's targets per team size: settled error (m) at most; every team: collision steps
#: at most 0.5 %, no episode over 5 % collision steps, no lost episode
TARGETS = {2: 1.0, 3: 0.8}
MAX_COLLISION_PCT = 0.5
MAX_EPISODE_COLLISION_PCT = 5.0


def portable(reason: str) -> str:
    """``reason`` with the repository's absolute path taken off a package file's name (the
    JSON and the tables do not name the machine's folders)."""
    return re.sub(r"'[^']*/(multiseek/models/[^']+)'", r"'\1'", reason)


def run_episodes(
    controller: str,
    target: str,
    n_seekers: int,
    seeds: Sequence[int],
    action_mode: str = "discrete",
    variants: dict[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Episodes ``seeds`` of ``controller`` with ``n_seekers`` seekers against ``target``
    (the seekers' ``action_mode``; a name of ``variants`` is its ``"controller"`` built with
    the other entries as constructor settings):
    per episode the SPEC 4 metrics, the decision times (ms per seeker per step) and the solver
    fallbacks; ``{"error": reason}`` when the controller cannot be built for this team."""
    try:
        import torch

        torch.set_num_threads(1)  # one thread per worker: the workers fill the cores
    except ImportError:
        pass
    config = scenario(target, n_seekers, action_mode=action_mode)
    try:
        env = MultiSeekEnv(config=config)
        settings = dict((variants or {}).get(controller, {}))
        policy = build_controller(settings.pop("controller", controller), config, **settings)
    except ValueError as err:
        return {"error": portable(str(err))}
    policies: dict[str, Any] = dict.fromkeys(env.seekers, policy)
    policies.update(target_policies(env, target))
    episodes = []
    for seed in seeds:
        ep = rollout(env, policies, seed=seed)  # re-seeds the controller
        counter = getattr(policy, "fallbacks", None)
        episodes.append(
            {
                "seed": seed,
                "metrics": ep.metrics,
                "decision_ms": step_ms_per_seeker(ep, n_seekers),
                "fallbacks": None if counter is None else int(counter),
            }
        )
    return {"episodes": episodes}


def summarize(controller: str, target: str, n_seekers: int, episodes: list[dict]) -> dict:
    """One table row from the episodes of one controller, target and team size."""
    metrics = [e["metrics"] for e in episodes]
    summary = summarize_episodes(metrics)
    settled = summary.metrics["tracking_error_settled"]
    collisions = np.array([m["collision_rate"] for m in metrics])
    errors = np.array([m["tracking_error_settled"] for m in metrics])
    separation = np.array([m["seeker_separation_violations"] for m in metrics])
    times = [t for e in episodes for t in e["decision_ms"]]
    fallbacks = [e["fallbacks"] for e in episodes if e["fallbacks"] is not None]
    row: dict[str, Any] = {
        "controller": controller,
        "target": target,
        "n_seekers": n_seekers,
        "episodes": len(episodes),
        "settled_m": settled.mean,
        "settled_ci95": settled.ci95,
        "collision_pct": 100.0 * float(collisions.mean()),
        "worst_episode_collision_pct": 100.0 * float(collisions.max()),
        "worst_episode_seed": int(episodes[int(np.argmax(collisions))]["seed"]),
        "lost_episodes": int(np.sum(errors > LOST_M)),
        "separation_violation_pct": 100.0 * float(separation.mean()),
        "median_decision_ms_per_seeker": float(np.median(times)) if times else None,
        "fallbacks": int(sum(fallbacks)) if fallbacks else None,
        "per_episode": [
            {
                "seed": e["seed"],
                "settled_m": e["metrics"]["tracking_error_settled"],
                "collision_rate": e["metrics"]["collision_rate"],
                "seeker_separation_violations": e["metrics"]["seeker_separation_violations"],
                "fallbacks": e["fallbacks"],
            }
            for e in episodes
        ],
    }
    row["meets_targets"] = meets_targets(row)
    return row


def meets_targets(row: dict[str, Any]) -> bool | None:
    """Whether a row meets the issue's targets (None for a team size without one)."""
    limit = TARGETS.get(int(row["n_seekers"]))
    if limit is None or row.get("settled_m") is None:
        return None
    return bool(
        row["settled_m"] <= limit
        and row["collision_pct"] <= MAX_COLLISION_PCT
        and row["worst_episode_collision_pct"] <= MAX_EPISODE_COLLISION_PCT
        and row["lost_episodes"] == 0
    )


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table."""
    head = (
        "| target | controller | S | settled m (95 % CI) | collision % | worst ep. coll. % "
        "| lost | sep. viol. % | ms/seeker | fallbacks | targets |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        if "error" in r:
            reason = portable(str(r["error"]))
            lines.append(
                f"| {r['target']} | {r['controller']} | {r['n_seekers']} | {reason} | | | | | | | |"
            )
            continue
        ci = r["settled_ci95"]
        ci_text = "" if ci is None else f" ({ci[0]:.2f}-{ci[1]:.2f})"
        ms = r["median_decision_ms_per_seeker"]
        meets = {None: "", True: "yes", False: "no"}[r["meets_targets"]]
        lines.append(
            f"| {r['target']} | {r['controller']} | {r['n_seekers']} "
            f"| {r['settled_m']:.2f}{ci_text} | {r['collision_pct']:.2f} "
            f"| {r['worst_episode_collision_pct']:.1f} | {r['lost_episodes']} "
            f"| {r['separation_violation_pct']:.2f} | {'' if ms is None else f'{ms:.1f}'} "
            f"| {'' if r['fallbacks'] is None else r['fallbacks']} | {meets} |"
        )
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """Settled error against the team size, one line per controller, one panel per target."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    targets = list(dict.fromkeys(r["target"] for r in rows))
    fig, axes = plt.subplots(1, len(targets), figsize=(5 * len(targets), 4), squeeze=False)
    for ax, target in zip(axes[0], targets, strict=True):
        for name in dict.fromkeys(r["controller"] for r in rows):
            done = [
                r
                for r in rows
                if r["target"] == target and r["controller"] == name and "error" not in r
            ]
            if not done:
                continue
            sizes = [r["n_seekers"] for r in done]
            means = np.array([r["settled_m"] for r in done])
            low = np.array(
                [(r["settled_ci95"] or (m, m))[0] for r, m in zip(done, means, strict=True)]
            )
            high = np.array(
                [(r["settled_ci95"] or (m, m))[1] for r, m in zip(done, means, strict=True)]
            )
            ax.errorbar(sizes, means, yerr=[means - low, high - means], marker="o", label=name)
        for size, limit in TARGETS.items():
            ax.plot([size], [limit], marker="*", color="k", markersize=10, linestyle="none")
        ax.set_xticks(sorted({r["n_seekers"] for r in rows}))
        ax.set_xlabel("seekers S")
        ax.set_ylabel("settled tracking error (m)")
        ax.set_yscale("log")
        ax.set_title(f"target: {target} (stars: issue targets)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", default="circle,greedy,mpc", help="comma list")
    parser.add_argument("--targets", default="patrol,constant_velocity", help="comma list")
    parser.add_argument("--seekers", default="1,2,3,4", help="team sizes, comma list")
    parser.add_argument(
        "--seeds", type=seed_list, default="0-99", help="first-last (inclusive) or a list"
    )
    parser.add_argument("--workers", type=int, default=1, help="processes")
    parser.add_argument("--chunk", type=int, default=10, help="episodes per task")
    # no defaults: a partial run never replaces the committed docs/team.json or its figure
    parser.add_argument("--json", type=Path, required=True, help="the table (JSON) to write")
    parser.add_argument("--png", type=Path, default=None, help="the plot of error against S")
    parser.add_argument(
        "--action-mode",
        choices=ACTION_MODES,
        default="discrete",
        help="the seekers' actions (discrete: the paper's 12 headings and hold)",
    )
    parser.add_argument(
        "--variants",
        type=json.loads,
        default={},
        help="named controller settings, rows of their own: "
        '\'{"greedy_h3": {"controller": "greedy", "standoff_horizon": 3}}\' '
        "(then --controllers greedy,greedy_h3)",
    )
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the rows of --json that this run does not measure (the same seeds and "
        "action mode; a row this run measures replaces its old one)",
    )
    args = parser.parse_args(argv)
    controllers = [c for c in args.controllers.split(",") if c]
    targets = [t for t in args.targets.split(",") if t]
    sizes = [int(s) for s in args.seekers.split(",") if s]
    seeds = args.seeds
    if args.workers < 1 or args.chunk < 1:
        raise ValueError(
            f"--workers and --chunk must be positive, got {args.workers}, {args.chunk}"
        )
    chunks = [seeds[i : i + args.chunk] for i in range(0, len(seeds), args.chunk)]
    tasks = [
        (c, t, s, chunk) for t in targets for c in controllers for s in sizes for chunk in chunks
    ]
    from tqdm import tqdm

    results: dict[tuple[str, str, int], list[dict]] = {}
    errors: dict[tuple[str, str, int], str] = {}
    bar = tqdm(total=sum(len(task[3]) for task in tasks), unit="ep", desc="team table")
    start = time.perf_counter()

    def collect(task: tuple[str, str, int, list[int]], out: dict[str, Any]) -> None:
        key = task[:3]
        if "error" in out:
            errors[key] = out["error"]
        else:
            results.setdefault(key, []).extend(out["episodes"])
        bar.update(len(task[3]))

    if args.workers == 1:
        for task in tasks:
            collect(task, run_episodes(*task, args.action_mode, args.variants))
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            futures = {
                pool.submit(run_episodes, *task, args.action_mode, args.variants): task
                for task in tasks
            }
            for future in as_completed(futures):
                collect(futures[future], future.result())
    bar.close()
    host = machine()  # each row names the machine that measured it
    rows = []
    for t in targets:
        for c in controllers:
            for s in sizes:
                key = (c, t, s)
                if key in errors:
                    rows.append(
                        {"controller": c, "target": t, "n_seekers": s, "error": errors[key]}
                    )
                else:
                    episodes = sorted(results[key], key=lambda e: e["seed"])
                    rows.append({**summarize(c, t, s, episodes), "machine": host})
    seeds_field = [seeds[0], seeds[-1]] if seeds == list(range(seeds[0], seeds[-1] + 1)) else seeds
    previous = json.loads(args.json.read_text()) if args.merge else None
    if previous is not None:
        rows = merge_rows(previous, rows, seeds_field, args.action_mode, str(args.json))
    document = {
        "seeds": seeds_field,
        "action_mode": args.action_mode,
        "lost_m": LOST_M,
        "targets": {
            "settled_m": TARGETS,
            "collision_pct": MAX_COLLISION_PCT,
            "worst_episode_collision_pct": MAX_EPISODE_COLLISION_PCT,
        },
        "wall_s": time.perf_counter() - start,
        "rows": rows,
    }
    if previous is not None:  # which runs the rows come from
        document["merged"] = [
            *previous.get("merged", []),
            {"controllers": controllers, "targets": targets, "seekers": sizes},
        ]
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(document, indent=1, default=_json_default) + "\n")
    if args.png is not None:
        plot(rows, args.png)
    print(markdown(rows))


def merge_rows(
    old: dict[str, Any],
    rows: list[dict[str, Any]],
    seeds: list[int],
    action_mode: str,
    source: str = "the table",
) -> list[dict[str, Any]]:
    """The rows of the table document ``old`` (read from ``source``) with ``rows`` in place of
    those of the same controller, target and team size (new ones added), ordered by target,
    controller (each in the order it first appears) and team size; a ValueError when ``old``
    was measured on other seeds or another action mode."""
    if old.get("seeds") != seeds or old.get("action_mode", "discrete") != action_mode:
        raise ValueError(
            f"--merge: {source} has seeds {old.get('seeds')} and action mode "
            f"{old.get('action_mode', 'discrete')!r}, this run {seeds} and {action_mode!r}"
        )

    def key(row: dict[str, Any]) -> tuple[str, str, int]:
        return row["controller"], row["target"], row["n_seekers"]

    new = {key(r): r for r in rows}
    merged = [new.pop(key(r), r) for r in old["rows"]] + list(new.values())
    # in table order: targets, then controllers as they first appear, then team sizes
    targets = list(dict.fromkeys(r["target"] for r in merged))
    controllers = list(dict.fromkeys(r["controller"] for r in merged))
    return sorted(
        merged,
        key=lambda r: (
            targets.index(r["target"]),
            controllers.index(r["controller"]),
            r["n_seekers"],
        ),
    )


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


if __name__ == "__main__":
    main()
