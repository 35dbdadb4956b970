"""The belief study of docs/belief.md: settled tracking error of the particle filters, and the
motion models, on the same episodes (seeds).

Three studies (each writes its section of ``docs/belief_study.json`` and prints a markdown
table):

* ``tuning`` (seeds 10,000 + k) and ``evaluation`` (seeds 0-99): the default filter
  (``particle_filter="regularised"``) and the paper's bootstrap filter at 2,000 particles, and
  the bootstrap filter at 10,000 and 50,000 particles, for each controller and target motion:
  settled error mean with its 95 % confidence interval, the paired difference to the
  50,000-particle bootstrap filter (same seeds) with its 95 % interval, and lost episodes
  (settled error over ``localize_threshold`` = 10 m) with those the reference keeps.
  ``--variants`` adds named config overrides (JSON) for tuning.
* ``motion``: the filter's motion models (``MOTION_MODELS`` below) on the patrol,
  constant-velocity, waypoint and zig-zag targets: settled error and the position NEES (the
  fraction of settled steps inside the two-sided 95 % chi-square(2) bounds, 0.95 for a
  consistent filter; ``baselines.filter_compare.position_nees``).

Run from the repository root, e.g.::

    PYTHONPATH=$PWD python benchmarks/belief_study.py evaluation --seeds 100 --greedy-seeds 100
    PYTHONPATH=$PWD python benchmarks/belief_study.py motion --seeds 100

Greedy at 50,000 particles takes about 4 s per episode: size ``--greedy-seeds``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from baselines.base import make
from baselines.filter_compare import NEES_HIGH, NEES_LOW, position_nees
from baselines.render_episode import scenario, target_policies
from multiseek.benchmark import machine
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

OUT = Path(__file__).resolve().parents[1] / "docs" / "belief_study.json"
#: the filters compared (config overrides); the last is the reference of the paired differences
FILTERS: dict[str, dict[str, Any]] = {
    "default_2k": {},  # the Rao-Blackwellised filter (since 2026-12-22), box margin 0.5
    "margin0_2k": {"rao_blackwellised_box_margin": 0.0},  # the default before 2026-12-25
    "regularised_2k": {"particle_filter": "regularised"},  # the default before 2026-12-22
    "bootstrap_2k": {"particle_filter": "bootstrap"},
    "bootstrap_10k": {"particle_filter": "bootstrap", "n_particles": 10_000},
    "bootstrap_50k": {"particle_filter": "bootstrap", "n_particles": 50_000},
}
REFERENCE = "bootstrap_50k"
#: the filter's motion models: 1 m of position noise per step on constant velocity (the paper's),
#: constant velocity with small acceleration noise, the manoeuvre mixture, and constant
#: velocity with less position noise (0.7, 0.5, 0.35 m per step)
MOTION_MODELS: dict[str, dict[str, Any]] = {
    "cv_position_noise": {},
    "cv_small_acceleration": {"position_noise": 0.1, "velocity_noise": 0.2},
    "manoeuvre": {"motion_model": "manoeuvre"},
    "cv_position_noise_0.7": {"position_noise": 0.7},
    "cv_position_noise_0.5": {"position_noise": 0.5},
    "cv_position_noise_0.35": {"position_noise": 0.35},
}
MOTION_TARGETS = ("patrol", "constant_velocity", "waypoints", "zigzag")
T95 = 1.959963984540054  # two-sided 95 % normal quantile (n >= 30 episodes)


def episodes(
    controller: str,
    target: str,
    seeds: range,
    *,
    overrides: dict[str, Any],
    nees: bool = False,
    label: str = "",
) -> dict[str, Any]:
    """Settled error (metres) of each episode of ``seeds``; with ``nees`` also the fraction of
    settled steps whose position NEES lies inside the 95 % bounds; ``label`` names the
    progress bar."""
    config = scenario(target, **overrides)  # a scripted motion, or the shipped evasive model
    env = MultiSeekEnv(config=config)
    policy = make(controller, config, seed=0)
    policies = {a: policy for a in env.possible_agents if a not in env.targets}
    policies |= target_policies(env, target)
    errors, inside, resets = [], [], []
    started = time.perf_counter()
    for seed in tqdm(seeds, desc=label or f"{controller} {target}", leave=False):
        values: list[float] = []
        flags: list[int] = []

        def on_step(
            e: MultiSeekEnv, values: list[float] = values, flags: list[int] = flags
        ) -> None:
            sim = e.simulator
            flags.append(int(sim.belief.reset_flags[0].any()))
            if nees and int(sim.state.step[0]) > config.settle_steps:
                values.append(
                    position_nees(
                        sim.belief.estimate()[0, 0],
                        sim.belief.covariance()[0, 0],
                        sim.state.targets[0, 0],
                    )
                )

        episode = rollout(env, policies, seed=seed, on_step=on_step)
        errors.append(float(episode.metrics["tracking_error_settled"]))
        resets.append(sum(flags))
        if nees:
            v = np.array(values)
            inside.append(
                float(np.mean((v >= NEES_LOW) & (v <= NEES_HIGH))) if len(v) else math.nan
            )
    out: dict[str, Any] = {
        "per_episode": errors,
        "resets": resets,
        "wall_s": time.perf_counter() - started,
        "machine": machine(),
        "date": time.strftime("%Y-%m-%d"),
    }
    if nees:
        out["nees_in_bounds"] = inside
    return out


def mean_ci(x: np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its 95 % interval."""
    return float(x.mean()), float(T95 * x.std(ddof=1) / math.sqrt(len(x)))


def summary(
    runs: dict[str, dict[str, Any]], threshold: float, reference: str = REFERENCE
) -> dict[str, dict[str, Any]]:
    """Per filter: mean ± 95 % CI, the paired difference to ``reference``, lost episodes."""
    ref = np.array(runs[reference]["per_episode"]) if reference in runs else None
    out = {}
    for name, run in runs.items():
        e = np.array(run["per_episode"])
        mean, ci = mean_ci(e)
        row: dict[str, Any] = {"mean": mean, "ci95": ci, "lost": int((e > threshold).sum())}
        if ref is not None and len(ref) == len(e):
            d, dci = mean_ci(e - ref)
            row.update(
                diff_to_reference=d,
                diff_ci95=dci,
                relative_to_reference=mean / float(ref.mean()) - 1.0,
                lost_kept_by_reference=int(((e > threshold) & (ref <= threshold)).sum()),
            )
        if "nees_in_bounds" in run:
            row["nees_in_bounds"] = float(np.nanmean(run["nees_in_bounds"]))
        row["resets"] = int(np.sum(run["resets"]))
        out[name] = row
    return out


def filter_table(result: dict[str, Any]) -> str:
    lines = [
        "| controller | target | filter | settled error (m) | paired diff to the reference | "
        "relative | lost (kept by the reference) |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, rows in result.items():
        controller, target = key.split("/")
        for name, r in rows.items():
            diff = (
                f"{r['diff_to_reference']:+.3f} ± {r['diff_ci95']:.3f}"
                if "diff_to_reference" in r
                else ""
            )
            rel = (
                f"{100 * r['relative_to_reference']:+.1f} %" if "relative_to_reference" in r else ""
            )
            kept = f" ({r['lost_kept_by_reference']})" if "lost_kept_by_reference" in r else ""
            lines.append(
                f"| {controller} | {target} | {name} | {r['mean']:.3f} ± {r['ci95']:.3f} | "
                f"{diff} | {rel} | {r['lost']}{kept} |"
            )
    return "\n".join(lines)


def motion_table(result: dict[str, Any]) -> str:
    lines = [
        "| target | motion model | settled error (m) | NEES in 95 % bounds | lost |",
        "|---|---|---|---|---|",
    ]
    for key, rows in result.items():
        target = key.split("/")[1]
        for name, r in rows.items():
            lines.append(
                f"| {target} | {name} | {r['mean']:.3f} ± {r['ci95']:.3f} | "
                f"{r['nees_in_bounds']:.3f} | {r['lost']} |"
            )
    return "\n".join(lines)


def save(section: str, payload: dict[str, Any], out: Path = OUT) -> None:
    """Write ``payload`` as ``section`` of the JSON file ``out`` (other sections kept)."""
    data = json.loads(out.read_text()) if out.exists() else {}
    data[section] = payload
    out.write_text(json.dumps(data, indent=1) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", choices=("tuning", "evaluation", "motion"))
    parser.add_argument("--seeds", type=int, default=100, help="episodes per circle run")
    parser.add_argument("--greedy-seeds", type=int, default=30, help="episodes per greedy run")
    parser.add_argument("--controllers", nargs="+", default=["circle", "greedy"])
    parser.add_argument("--targets", nargs="+", default=["patrol", "constant_velocity"])
    parser.add_argument("--filters", nargs="+", default=list(FILTERS), help="names of FILTERS")
    parser.add_argument("--variants", default="{}", help="JSON {name: config overrides}")
    parser.add_argument("--section", default=None, help="JSON section (default: the study)")
    parser.add_argument("--reference", default=REFERENCE, help="filter of the paired diffs")
    parser.add_argument("--out", type=Path, default=OUT, help="the JSON file")
    args = parser.parse_args()
    start = 0 if args.study == "evaluation" else 10_000
    threshold = ScenarioConfig().localize_threshold
    variants = {name: FILTERS[name] for name in args.filters} | json.loads(args.variants)
    result: dict[str, Any] = {}
    raw: dict[str, Any] = {}
    if args.study == "motion":
        for target in (
            args.targets if args.targets != ["patrol", "constant_velocity"] else MOTION_TARGETS
        ):
            runs = {
                name: episodes(
                    "circle",
                    target,
                    range(start, start + args.seeds),
                    overrides=kw,
                    nees=True,
                    label=f"{target} {name}",
                )
                for name, kw in (MOTION_MODELS | json.loads(args.variants)).items()
            }
            raw[f"circle/{target}"] = runs
            result[f"circle/{target}"] = summary(runs, threshold)
            print(motion_table({f"circle/{target}": result[f"circle/{target}"]}), flush=True)
        save(
            args.section or "motion",
            {"seeds": [start, start + args.seeds], "summary": result, "runs": raw},
            args.out,
        )
        print(motion_table(result))
        return
    seeds_of = {"circle": args.seeds, "greedy": args.greedy_seeds, "first": start}
    for controller in args.controllers:
        count = args.greedy_seeds if controller == "greedy" else args.seeds
        seeds = range(start, start + count)
        for target in args.targets:
            runs: dict[str, Any] = {}
            key = f"{controller}/{target}"
            raw[key] = runs
            for name, kw in variants.items():
                runs[name] = episodes(
                    controller, target, seeds, overrides=kw, label=f"{controller} {target} {name}"
                )
                result[key] = summary(runs, threshold, args.reference)
                save(
                    args.section or args.study,
                    {"seeds": seeds_of, "summary": result, "runs": raw},
                    args.out,
                )
            print(filter_table({key: result[key]}), flush=True)
    save(args.section or args.study, {"seeds": seeds_of, "summary": result, "runs": raw}, args.out)
    print(filter_table(result))


if __name__ == "__main__":
    main()
