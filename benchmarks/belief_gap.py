"""Where a seeker's gap to the 50,000-particle filter comes from: the filter, or the flight
(docs/belief.md, "The filter's share of the gap"; issue 15).

The belief study compares closed loops: the seeker flies on the filter that is measured, so
the 2,000- and the 50,000-particle runs of a seed fly different paths and read different
bearings. This script splits that gap in two. For each seed and controller:

* ``flown_2k``: the controller flies on the default filter at 2,000 particles (the belief
  study's ``default_2k``); its settled error;
* ``replay_50k``: the paper's bootstrap filter at 50,000 particles fed the readings of that
  same flight (the same seeker poses and bearings, ``baselines.filter_compare.run_filter``);
* ``flown_50k``: the controller flies on the 50,000-particle bootstrap filter (the belief
  study's reference, ``bootstrap_50k``).

``flown_2k - flown_50k`` is the belief study's paired gap; ``flown_2k - replay_50k`` is the
filter's share (one set of readings, two filters); ``replay_50k - flown_50k`` is the
flight's share (one filter, the readings of two flights: where the controller flew because it
planned on 2,000 particles). The default filter replayed on the flight's readings
(``replay_2k``) must equal ``flown_2k`` exactly; the script checks it. Settled error: the mean
position error (metres) over the steps after ``settle_steps``, as ``tracking_error_settled``.

    PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers circle greedy \\
        --targets patrol constant_velocity --seeds 0-99 --workers 2 \\
        --json benchmarks/results/belief_gap.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import _common
import numpy as np
from tqdm import tqdm

from baselines.base import make
from baselines.filter_compare import run_filter
from baselines.render_episode import scenario
from multiseek.belief.filters import ParticleFilter
from multiseek.benchmark import machine
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

#: the reference filter's config overrides (the belief study's ``bootstrap_50k``)
REFERENCE: dict[str, Any] = {"particle_filter": "bootstrap", "n_particles": 50_000}
#: the figures per episode, in the order of the table
COLUMNS = ("flown_2k", "replay_50k", "flown_50k")


def reference_filter(config: ScenarioConfig, seed: int) -> ParticleFilter:
    """The 50,000-particle bootstrap filter, standalone, seeded like the env's belief."""
    return ParticleFilter(config=config.replace(**REFERENCE), seed=seed)


def settled(error: np.ndarray, settle_steps: int) -> float:
    """Mean of the per-step errors after ``settle_steps`` (``tracking_error_settled``)."""
    return float(error[settle_steps:].mean()) if error.size > settle_steps else float(error[-1])


def run(task: tuple[str, str, list[int]]) -> dict[str, Any]:
    """One chunk of seeds of one controller and target: the three figures per seed."""
    controller, target, seeds = task
    config = scenario(target)
    env = MultiSeekEnv(config=config)
    reference_env = MultiSeekEnv(config=config.replace(**REFERENCE))
    policy = make(controller, config, seed=0)
    reference_policy = make(controller, reference_env.config, seed=0)
    out = []
    for seed in seeds:
        episode = rollout(env, dict.fromkeys(env.seekers, policy), seed=seed, record=True)
        flown = float(episode.metrics["tracking_error_settled"])
        belief_seed = int(env.simulator.belief_seeds[0])
        seekers = np.array(episode.seekers[1:])
        truth = np.array(episode.targets[1:])[:, 0]
        readings = np.array(episode.measurements)[:, :, 0]
        replay, _ = run_filter("particle", config, seekers, readings, truth, belief_seed)
        replay_2k = settled(replay.error, config.settle_steps)
        if not np.isclose(replay_2k, flown, rtol=0.0, atol=1e-9):
            raise RuntimeError(
                f"seed {seed}: the replayed default filter gives {replay_2k} m, the env {flown} m"
            )
        started = time.perf_counter()
        ref, _ = run_filter(
            "bootstrap_50k", config, seekers, readings, truth, belief_seed, reference_filter
        )
        replay_s = time.perf_counter() - started
        reference = rollout(
            reference_env, dict.fromkeys(reference_env.seekers, reference_policy), seed=seed
        )
        out.append(
            {
                "seed": seed,
                "flown_2k": flown,
                "replay_50k": settled(ref.error, config.settle_steps),
                "flown_50k": float(reference.metrics["tracking_error_settled"]),
                "replay_50k_s": replay_s,
            }
        )
    env.close()
    reference_env.close()
    return {"controller": controller, "target": target, "episodes": out}


def summarize(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Means ± 95 % and the paired differences of the three figures over ``episodes``."""
    values = {c: np.array([e[c] for e in episodes]) for c in COLUMNS}
    row: dict[str, Any] = {"episodes": len(episodes)}
    for c in COLUMNS:
        mean, half = _common.paired_difference(values[c], np.zeros_like(values[c]))
        row[c] = {"mean": mean, "ci95": half}
        row[f"{c}_lost"] = int((values[c] > _common.LOST_M).sum())
    pairs = {
        "gap": ("flown_2k", "flown_50k"),
        "filter_share": ("flown_2k", "replay_50k"),
        "flight_share": ("replay_50k", "flown_50k"),
    }
    reference = float(values["flown_50k"].mean())
    for name, (a, b) in pairs.items():
        mean, half = _common.paired_difference(values[a], values[b])
        row[name] = {"mean": mean, "ci95": half, "relative": mean / reference}
    return row


def markdown(rows: dict[str, dict[str, Any]]) -> str:
    """The table of docs/belief.md, "The filter's share of the gap"."""
    head = (
        "| controller | target | flown on 2k (m) | 50k on those readings (m) | flown on 50k (m) "
        "| gap | the filter's share | the flight's share |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for key, row in rows.items():
        controller, target = key.split("/")
        cells = [f"{row[c]['mean']:.3f} ± {row[c]['ci95']:.3f}" for c in COLUMNS]
        shares = [
            f"{row[s]['mean']:+.3f} ± {row[s]['ci95']:.3f} ({100 * row[s]['relative']:+.1f} %)"
            for s in ("gap", "filter_share", "flight_share")
        ]
        lines.append("| " + " | ".join([controller, target, *cells, *shares]) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", nargs="+", default=["circle", "greedy"])
    parser.add_argument("--targets", nargs="+", default=["patrol", "constant_velocity"])
    parser.add_argument("--seeds", type=_common.seed_range, default="0-99")
    parser.add_argument("--chunk", type=int, default=5, help="episodes per task")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    os.environ.setdefault("MULTISEEK_THREADS", "1")  # one numba thread per worker
    seeds = list(args.seeds)
    chunks = [seeds[i : i + args.chunk] for i in range(0, len(seeds), args.chunk)]
    tasks = [(c, t, chunk) for c in args.controllers for t in args.targets for chunk in chunks]
    runs: dict[str, list[dict[str, Any]]] = {
        f"{c}/{t}": [] for c in args.controllers for t in args.targets
    }
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        for out in tqdm(pool.map(run, tasks), total=len(tasks), desc="belief gap"):
            runs[f"{out['controller']}/{out['target']}"].extend(out["episodes"])
    rows = {key: summarize(episodes) for key, episodes in runs.items()}
    if args.json is not None:
        payload = {
            "seeds": [seeds[0], seeds[-1]],
            "reference": REFERENCE,
            "machine": machine(),
            "seconds": time.perf_counter() - started,
            "rows": rows,
            "per_episode": {k: sorted(v, key=lambda e: e["seed"]) for k, v in runs.items()},
        }
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
