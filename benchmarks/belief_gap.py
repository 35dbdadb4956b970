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

``--variants '{NAME: {FIELD: VALUE}}'`` replays more particle filters (the default config with
those fields) on the same flights, each against ``replay_50k`` (its own filter's share) and
against the default (``replay_2k``): a screen of filter settings that needs no new flight per
setting, for the tuning seeds. ``--no-flown-reference`` skips ``flown_50k`` (the slowest
part). ``--fields '{FIELD: VALUE}'`` sets config fields of the flown filter (and so of every
variant, which adds its own on top): ``{"rao_blackwellised_box_margin": 0.0}`` is the default
filter before 2026-12-25, which the stored splits and replays of docs/belief.md were run on.
A variant's field ``belief_class: "module:Class"`` replays a prototype of ``benchmarks/rbpf/``
(a ``ParticleBelief`` subclass) in place of the library's filter.

    PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers circle greedy \\
        --targets patrol constant_velocity --seeds 0-99 --workers 2 \\
        --json benchmarks/results/belief_gap.json
    PYTHONPATH=$PWD python benchmarks/belief_gap.py --seeds 10000-10099 --no-flown-reference \
        --variants '{"ess0.5": {"resample_ess": 0.5}}' --json benchmarks/results/belief_replay.json
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import _common
import numpy as np
from tqdm import tqdm

from baselines.base import make
from baselines.filter_compare import run_filter
from baselines.render_episode import scenario
from multiseek.belief import filters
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


def _variant_filter(config: ScenarioConfig, seed: int) -> ParticleFilter:
    """A replayed variant: the particle filter of ``config``, seeded like the env's belief."""
    return ParticleFilter(config=config, seed=seed)


def _prototype_factory(belief_class: str) -> Callable[[ScenarioConfig, int], ParticleFilter]:
    """A replayed prototype: ``ParticleFilter`` over ``belief_class`` (``module:Class`` of
    ``benchmarks/rbpf/``, a ``ParticleBelief`` subclass) instead of ``ParticleBelief``."""
    module, _, name = belief_class.partition(":")
    prototypes = str(Path(__file__).resolve().parent / "rbpf")
    if prototypes not in sys.path:
        sys.path.insert(0, prototypes)
    cls = getattr(importlib.import_module(module), name)

    def build(config: ScenarioConfig, seed: int) -> ParticleFilter:
        original = filters.ParticleBelief
        filters.ParticleBelief = cls
        try:
            return ParticleFilter(config=config, seed=seed)
        finally:
            filters.ParticleBelief = original

    return build


def split_fields(fields: dict[str, Any]) -> tuple[dict[str, Any], str | None]:
    """A variant's config fields and its ``belief_class`` (None: the library's filter)."""
    config_fields = {k: v for k, v in fields.items() if k != "belief_class"}
    return config_fields, fields.get("belief_class")


def settled(error: np.ndarray, settle_steps: int) -> float:
    """Mean of the per-step errors after ``settle_steps`` (``tracking_error_settled``)."""
    return float(error[settle_steps:].mean()) if error.size > settle_steps else float(error[-1])


#: one task: controller, target, seeds, the replayed variants, whether to fly on the reference,
#: the flown filter's config fields
Task = tuple[str, str, list[int], dict[str, dict[str, Any]], bool, dict[str, Any]]


def run(task: Task) -> dict[str, Any]:
    """One chunk of seeds of one controller and target: the figures per seed."""
    controller, target, seeds, variants, fly_reference, fields = task
    config = scenario(target, **fields)
    env = MultiSeekEnv(config=config)
    policy = make(controller, config, seed=0)
    if fly_reference:
        reference_env = MultiSeekEnv(config=config.replace(**REFERENCE))
        reference_policy = make(controller, reference_env.config, seed=0)
    variant_configs, factories = {}, {}
    for name, fields in variants.items():
        config_fields, belief_class = split_fields(fields)
        variant_configs[name] = config.replace(**config_fields)
        factories[name] = (
            _variant_filter if belief_class is None else _prototype_factory(belief_class)
        )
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
        row: dict[str, Any] = {
            "seed": seed,
            "flown_2k": flown,
            "replay_50k": settled(ref.error, config.settle_steps),
            "replay_50k_s": replay_s,
        }
        for name, variant in variant_configs.items():
            replayed, _ = run_filter(
                name, variant, seekers, readings, truth, belief_seed, factories[name]
            )
            row[name] = settled(replayed.error, config.settle_steps)
            row[f"{name}_resets"] = replayed.resets
        if fly_reference:
            reference = rollout(
                reference_env, dict.fromkeys(reference_env.seekers, reference_policy), seed=seed
            )
            row["flown_50k"] = float(reference.metrics["tracking_error_settled"])
        out.append(row)
    env.close()
    if fly_reference:
        reference_env.close()
    return {"controller": controller, "target": target, "episodes": out}


def summarize(episodes: list[dict[str, Any]], variants: tuple[str, ...] = ()) -> dict[str, Any]:
    """Means ± 95 % and the paired differences over ``episodes``: the three figures (where
    ``flown_50k`` was flown) and each replayed variant's."""
    columns = [c for c in COLUMNS if c in episodes[0]]
    values = {c: np.array([e[c] for e in episodes]) for c in (*columns, *variants)}
    row: dict[str, Any] = {"episodes": len(episodes)}
    for c in values:
        mean, half = _common.mean_ci95(values[c])
        row[c] = {"mean": mean, "ci95": half}
        row[f"{c}_lost"] = int((values[c] > _common.LOST_M).sum())
    pairs = {"filter_share": ("flown_2k", "replay_50k")}
    if "flown_50k" in values:
        pairs |= {"gap": ("flown_2k", "flown_50k"), "flight_share": ("replay_50k", "flown_50k")}
    for name in variants:
        pairs |= {f"{name}_share": (name, "replay_50k"), f"{name}_gain": (name, "flown_2k")}
    reference = float(values["flown_50k" if "flown_50k" in values else "replay_50k"].mean())
    for name, (a, b) in pairs.items():
        mean, half = _common.paired_difference(values[a], values[b])
        row[name] = {"mean": mean, "ci95": half, "relative": mean / reference}
    for name in variants:
        row[f"{name}_resets"] = int(sum(e[f"{name}_resets"] for e in episodes))
    return row


def share_cell(row: dict[str, Any], key: str) -> str:
    """``+mean ± ci (+relative %)`` of the paired difference ``row[key]``."""
    d = row[key]
    return f"{d['mean']:+.3f} ± {d['ci95']:.3f} ({100 * d['relative']:+.1f} %)"


def variants_markdown(rows: dict[str, dict[str, Any]], variants: tuple[str, ...]) -> str:
    """The replayed variants: settled error, against the 50k filter on the same readings and
    against the default."""
    lines = [
        "| controller | target | filter | settled error (m) | against the 50k filter, same "
        "readings | against the default | lost | resets |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, row in rows.items():
        controller, target = key.split("/")
        for name in ("flown_2k", *variants, "replay_50k"):
            value = f"{row[name]['mean']:.3f} ± {row[name]['ci95']:.3f}"
            share = "filter_share" if name == "flown_2k" else f"{name}_share"
            against = share_cell(row, share) if name != "replay_50k" else ""
            gain = share_cell(row, f"{name}_gain") if name in variants else ""
            resets = str(row.get(f"{name}_resets", ""))
            label = {"flown_2k": "default", "replay_50k": "bootstrap_50k"}.get(name, name)
            cells = [controller, target, label, value, against, gain, str(row[f"{name}_lost"])]
            lines.append("| " + " | ".join([*cells, resets]) + " |")
    return "\n".join(lines)


def markdown(rows: dict[str, dict[str, Any]]) -> str:
    """The table of docs/belief.md, "The filter's share of the gap"."""
    head = (
        "| controller | target | flown on 2k (m) | 50k on those readings (m) | flown on 50k (m) "
        "| gap | the filter's share | the flight's share | lost (flown on 2k / on 50k) |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for key, row in rows.items():
        controller, target = key.split("/")
        cells = [f"{row[c]['mean']:.3f} ± {row[c]['ci95']:.3f}" for c in COLUMNS]
        shares = [share_cell(row, s) for s in ("gap", "filter_share", "flight_share")]
        lost = f"{row['flown_2k_lost']} / {row['flown_50k_lost']}"
        lines.append("| " + " | ".join([controller, target, *cells, *shares, lost]) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", nargs="+", default=["circle", "greedy"])
    parser.add_argument("--targets", nargs="+", default=["patrol", "constant_velocity"])
    parser.add_argument("--seeds", type=_common.seed_range, default="0-99")
    parser.add_argument("--chunk", type=int, default=5, help="episodes per task")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--variants", type=json.loads, default={}, help="JSON {name: fields}")
    parser.add_argument("--no-flown-reference", action="store_true", help="skip flown_50k")
    parser.add_argument(
        "--fields", type=json.loads, default={}, help="JSON {field: value} of the flown filter"
    )
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    variants: dict[str, dict[str, Any]] = args.variants
    reserved = {*COLUMNS, "replay_2k", "seed"}
    if reserved & set(variants):
        parser.error(f"--variants: names {sorted(reserved & set(variants))} are taken")
    base: dict[str, Any] = args.fields
    try:
        ScenarioConfig(**base)
    except (TypeError, ValueError) as error:
        parser.error(f"--fields: {error}")
    for name, fields in variants.items():  # a bad field is argparse's error before any run
        try:
            ScenarioConfig(**base).replace(**split_fields(fields)[0])
        except (TypeError, ValueError) as error:
            parser.error(f"--variants {name!r}: {error}")
    fly = not args.no_flown_reference
    os.environ.setdefault("MULTISEEK_THREADS", "1")  # one numba thread per worker
    seeds = list(args.seeds)
    chunks = [seeds[i : i + args.chunk] for i in range(0, len(seeds), args.chunk)]
    tasks = [
        (c, t, chunk, variants, fly, base)
        for c in args.controllers
        for t in args.targets
        for chunk in chunks
    ]
    runs: dict[str, list[dict[str, Any]]] = {
        f"{c}/{t}": [] for c in args.controllers for t in args.targets
    }
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        for out in tqdm(pool.map(run, tasks), total=len(tasks), desc="belief gap"):
            runs[f"{out['controller']}/{out['target']}"].extend(out["episodes"])
    names = tuple(variants)
    rows = {key: summarize(episodes, names) for key, episodes in runs.items()}
    if args.json is not None:
        payload = {
            "seeds": [seeds[0], seeds[-1]],
            "reference": REFERENCE,
            "fields": base,
            "variants": variants,
            "flown_reference": fly,
            "machine": machine(),
            "seconds": time.perf_counter() - started,
            "rows": rows,
            "per_episode": {k: sorted(v, key=lambda e: e["seed"]) for k, v in runs.items()},
        }
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
    if fly:
        print(markdown(rows))
    if names or not fly:
        print(variants_markdown(rows, names))


if __name__ == "__main__":
    main()
