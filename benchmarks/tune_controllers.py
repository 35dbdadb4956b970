"""Tuning of the scripted and planning controllers' hand-set parameters on the tuning seeds
(10,000 and up), never on the evaluation seeds 0-99 (issue 17): ``docs/tuning.json`` and
``docs/tuning.md``.

Each controller's parameters are tuned one at a time, in the order of ``STAGES``, on a small
grid around the value in force (the default, or the value an earlier stage chose): every grid
value is run on the same episodes (seeds ``10000 .. 10000 + episodes - 1``, common random
numbers) through ``multiseek.rollout`` with the controller built by ``baselines.base.make(name,
config, **parameters)`` on the patrol target with the default filter, the same episodes and
metrics as ``multiseek compare``. Single-seeker parameters are tuned with one seeker, the
team's (phase spacing, separation) with two.

The rule (``choose``): a grid value qualifies when its mean collision rate (the share of steps
on which a seeker is within ``safe_distance`` of the target) is at most ``MAX_COLLISION_RATE``
(0.5 %). The value in force, if it qualifies, stays unless a qualifying value has a lower
settled tracking error (steps 26-100, metres) with 95 % confidence (the paired per-episode
difference's interval below 0); then the lowest mean of those. If the value in force does not
qualify, the qualifying value of lowest mean settled error; if none qualifies, the fewest
collisions. The chosen value stays in force for the controller's later stages.

Run from the repository root::

    PYTHONPATH=$PWD python benchmarks/tune_controllers.py --workers 2

``--controllers circle greedy`` tunes only those (the others' sections of the JSON are kept).
"""

from __future__ import annotations

import argparse
import inspect
import json
import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.base import make
from baselines.render_episode import scenario
from multiseek.env import MultiSeekEnv
from multiseek.metrics import mean_interval, summarize_episodes
from multiseek.rollout import rollout

DOCS = Path(__file__).resolve().parents[1] / "docs"
SCRIPT = "benchmarks/tune_controllers.py"
#: the first tuning seed: tuning and selection use seeds from here up, evaluation 0-99
TUNING_SEED = 10_000
#: the collision cap of the rule (mean share of steps in collision)
MAX_COLLISION_RATE = 0.005
#: the episode metrics kept per episode
METRICS = (
    "tracking_error",
    "tracking_error_settled",
    "paper_settled_error",
    "collision_rate",
    "average_cost",
    "time_to_localize",
)
#: episodes per worker task
CHUNK = 10
RULE = (
    "a grid value qualifies with mean collision rate <= 0.5 % of steps. The value in force "
    "(if it qualifies) stays unless a qualifying value has lower settled error (steps 26-100) "
    "with 95 % confidence (paired interval against the value in force below 0): then the "
    "lowest mean of those. If the value in force does not qualify: the qualifying value of "
    "lowest mean settled error (none: the fewest collisions). Parameters are tuned one at a "
    "time in the order listed; a chosen value stays in force for the controller's later "
    "stages."
)


@dataclass(frozen=True)
class Stage:
    """One parameter's grid: the controller, the team size and the episodes it is run on."""

    controller: str
    parameter: str
    grid: tuple[float, ...]
    n_seekers: int = 1
    episodes: int = 100


#: per controller, its parameters in the order they are tuned (greedy and the mpc on fewer
#: episodes: about 1 s (one seeker) to 3 s (two) and 1 s of CPU per episode)
STAGES: dict[str, tuple[Stage, ...]] = {
    "circle": (
        Stage("circle", "radius", (15.0, 18.0, 20.0, 22.0, 25.0, 28.0, 32.0)),
        Stage("circle", "gain", (1.0, 2.0, 3.0, 4.0)),
        Stage("circle", "lead", (0.0, 1.0, 2.0, 3.0)),
        Stage("circle", "wall_margin", (2.5, 5.0, 7.5, 10.0)),
        Stage("circle", "pair_spacing_deg", (60.0, 75.0, 90.0, 120.0, 150.0), n_seekers=2),
        Stage("circle", "team_speed", (0.6, 0.7, 0.8, 0.9, 1.0), n_seekers=2),
        Stage("circle", "phase_gain", (1.0, 2.0, 3.0, 5.0), n_seekers=2),
        Stage("circle", "exit_fraction", (0.6, 0.7, 0.8, 0.9), n_seekers=2),
    ),
    "greedy": (
        Stage("greedy", "standoff_weight", (0.5, 1.0, 2.0), episodes=50),
        Stage("greedy", "standoff_margin", (2.5, 5.0, 10.0), episodes=50),
        Stage("greedy", "separation_weight", (0.5, 1.0, 2.0), n_seekers=2, episodes=20),
        Stage("greedy", "min_separation", (5.0, 10.0, 15.0), n_seekers=2, episodes=20),
    ),
    "mpc": (
        Stage("mpc", "horizon", (4, 6, 8, 12), episodes=30),
        Stage("mpc", "margin", (2.5, 5.0, 10.0), episodes=30),
        Stage("mpc", "uncertainty_scale", (0.0, 1.0, 2.0), episodes=30),
        Stage("mpc", "min_separation", (5.0, 10.0, 15.0), n_seekers=2, episodes=20),
    ),
}


def run_episodes(
    controller: str, n_seekers: int, parameters: dict[str, Any], seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """Episodes ``seeds`` of ``make(controller, config, **parameters)`` on the patrol target
    with ``n_seekers`` seekers: per episode its seed and ``METRICS`` (a worker's task)."""
    config = scenario("patrol", n_seekers)
    env = MultiSeekEnv(config=config)
    policy = make(controller, config, **parameters)
    records = []
    for seed in seeds:
        ep = rollout(env, dict.fromkeys(env.seekers, policy), seed=seed)
        record: dict[str, Any] = {"seed": seed, **{m: ep.metrics[m] for m in METRICS}}
        fallbacks = getattr(policy, "fallbacks", None)
        if fallbacks is not None:
            record["fallbacks"] = int(fallbacks)
        records.append(record)
    return records


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Means with their 95 % intervals of the episodes ``records`` (as ``multiseek compare``)."""
    summary = summarize_episodes(records, METRICS)
    out: dict[str, Any] = {"episodes": summary.episodes}
    for name in METRICS:
        m = summary.metrics[name]
        out[name] = m.mean
        out[f"{name}_ci95"] = None if m.ci95 is None else [float(v) for v in m.ci95]
    out["localized_fraction"] = summary.localized_fraction
    if all("fallbacks" in r for r in records):
        out["fallbacks"] = int(sum(r["fallbacks"] for r in records))
    return out


def paired(
    records: list[dict[str, Any]], reference: list[dict[str, Any]], metric: str
) -> tuple[float, list[float] | None]:
    """The mean per-episode difference ``records - reference`` of ``metric`` (paired by seed)
    and its normal-approximation 95 % interval."""
    by_seed = {r["seed"]: r[metric] for r in reference}
    summary = mean_interval([r[metric] - by_seed[r["seed"]] for r in records])
    mean = float("nan") if summary.mean is None else summary.mean  # no episode: nan, as numpy
    return mean, None if summary.ci95 is None else list(summary.ci95)


def choose(
    points: Sequence[dict[str, Any]],
    incumbent: int | None = None,
    max_collision_rate: float = MAX_COLLISION_RATE,
) -> int:
    """The index of the chosen grid point (each a ``summarise`` dict, with
    ``settled_minus_incumbent_ci95`` where ``incumbent`` is given).

    With the value in force (``points[incumbent]``) under the collision cap, it stays unless
    another point under the cap has lower settled error with 95 % confidence (its paired
    interval against the value in force lies below 0): then the lowest mean of those. Otherwise
    the lowest mean settled error under the cap, and with none under it the fewest collisions
    (ties: the earlier point)."""
    if not points:
        raise ValueError("choose needs at least one grid point, got 0")
    if incumbent is not None and not 0 <= incumbent < len(points):
        raise ValueError(f"incumbent must index the points, got {incumbent!r}")
    eligible = [k for k, p in enumerate(points) if p["collision_rate"] <= max_collision_rate]
    if incumbent is not None and incumbent in eligible:
        better = [
            k
            for k in eligible
            if (ci := points[k].get("settled_minus_incumbent_ci95")) is not None and ci[1] < 0
        ]
        if not better:
            return incumbent
        eligible = better
    if eligible:
        return min(eligible, key=lambda k: points[k]["tracking_error_settled"])
    return min(range(len(points)), key=lambda k: points[k]["collision_rate"])


class _Inline(Executor):
    """An executor that runs each task at once in the calling process (one worker)."""

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as err:
            future.set_exception(err)
        return future


class Tuner:
    """Runs every controller's stages in turn on a process pool (the controllers' stages
    side by side) and keeps each grid point's episodes (a point met again is not rerun)."""

    def __init__(
        self,
        controllers: Sequence[str],
        workers: int,
        max_episodes: int | None = None,
        cache: Path | None = None,
        on_stage: Callable[[dict[str, dict[str, Any]]], None] | None = None,
    ) -> None:
        unknown = sorted(set(controllers) - set(STAGES))
        if unknown:
            raise ValueError(f"unknown controllers {unknown}; tunable: {sorted(STAGES)}")
        if workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        self.controllers = list(controllers)
        if max_episodes is not None and max_episodes < 2:
            raise ValueError(f"max_episodes must be at least 2, got {max_episodes!r}")
        self.workers = workers
        self.max_episodes = max_episodes
        self.cache: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        self.sections: dict[str, dict[str, Any]] = {}
        #: a JSON-lines file of finished episodes (a run cut off goes on where it stopped)
        self.cache_path = cache
        self.known: dict[tuple[Any, ...], dict[int, dict[str, Any]]] = {}
        if cache is not None and cache.exists():
            for line in cache.read_text().splitlines():
                entry = json.loads(line)
                key = (entry["controller"], entry["n_seekers"], json.dumps(entry["parameters"]))
                self.known.setdefault(key, {})[entry["record"]["seed"]] = entry["record"]
        #: called with the sections after each stage (to write the figures so far)
        self.on_stage = on_stage

    def key(self, stage: Stage, parameters: dict[str, Any]) -> tuple[Any, ...]:
        """The cache key of ``parameters`` on ``stage``'s scenario and episodes."""
        episodes = self.episodes(stage)
        return (stage.controller, stage.n_seekers, episodes, tuple(sorted(parameters.items())))

    def run(self) -> dict[str, dict[str, Any]]:
        """Tune every controller: per controller its defaults, chosen values and stages."""
        progress = dict.fromkeys(self.controllers, 0)
        in_force: dict[str, dict[str, Any]] = {}
        for name in self.controllers:
            defaults = self.defaults(name)
            in_force[name] = dict(defaults)
            self.sections[name] = {"defaults": defaults, "chosen": in_force[name], "stages": []}
        started = time.perf_counter()
        pool: Executor = _Inline()
        if self.workers > 1:
            ctx = multiprocessing.get_context("spawn")
            pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        pending: dict[Future[list[dict[str, Any]]], tuple[str, tuple[Any, ...]]] = {}
        waiting: dict[str, list[tuple[Any, ...]]] = {}
        #: chunks not yet given to the pool: the earlier controllers of ``controllers`` first,
        #: at most ``workers`` chunks in the pool (so a short stage never waits behind a long one)
        queued: list[tuple[int, int, str, tuple[Any, ...], int, dict[str, Any], list[int]]] = []
        order = {name: k for k, name in enumerate(self.controllers)}

        def feed() -> None:
            queued.sort(key=lambda q: q[:2])
            while queued and len(pending) < self.workers:
                _, _, name, key, n_seekers, parameters, chunk = queued.pop(0)
                fut = pool.submit(run_episodes, name, n_seekers, parameters, chunk)
                pending[fut] = (name, key)

        def advance(name: str) -> None:
            """Submit ``name``'s next stage; a stage with every point known finishes now."""
            while progress[name] < len(STAGES[name]):
                stage = STAGES[name][progress[name]]
                if name in waiting:  # the stage's episodes are all in: choose
                    chosen = self.finish(stage, in_force[name], waiting.pop(name))
                    in_force[name][stage.parameter] = chosen
                    minutes = (time.perf_counter() - started) / 60
                    print(f"[{minutes:5.1f} min] {name} {stage.parameter} = {chosen}", flush=True)
                    progress[name] += 1
                    if self.on_stage is not None:
                        self.on_stage(self.sections)
                    continue
                keys, submitted = [], False
                seeds = list(range(TUNING_SEED, TUNING_SEED + self.episodes(stage)))
                for value in stage.grid:
                    parameters = {**in_force[name], stage.parameter: value}
                    key = self.key(stage, parameters)
                    keys.append(key)
                    if key in self.cache:
                        continue
                    known = self.known.get(self.known_key(name, stage, parameters), {})
                    self.cache[key] = [known[s] for s in seeds if s in known]
                    todo = [s for s in seeds if s not in known]
                    for k in range(0, len(todo), CHUNK):
                        chunk = todo[k : k + CHUNK]
                        entry = (order[name], len(queued) + len(pending), name, key)
                        queued.append((*entry, stage.n_seekers, parameters, chunk))
                        submitted = True
                waiting[name] = keys
                if submitted:
                    return

        with pool:
            for name in self.controllers:
                advance(name)
            feed()
            while pending:
                done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                finished = set()
                for fut in done:
                    name, key = pending.pop(fut)
                    records = fut.result()
                    self.cache[key].extend(records)
                    self.remember(key, records)
                    finished.add(name)
                for name in finished:
                    busy = any(n == name for n, _ in pending.values())
                    if not busy and not any(q[2] == name for q in queued):
                        advance(name)
                feed()
        return self.sections

    @staticmethod
    def known_key(name: str, stage: Stage, parameters: dict[str, Any]) -> tuple[Any, ...]:
        return (name, stage.n_seekers, json.dumps(dict(sorted(parameters.items()))))

    def remember(self, key: tuple[Any, ...], records: list[dict[str, Any]]) -> None:
        """Append the finished episodes ``records`` of the point ``key`` to the cache file."""
        if self.cache_path is None:
            return
        name, n_seekers, _, items = key
        parameters = dict(items)
        with self.cache_path.open("a") as out:
            for record in records:
                entry = {
                    "controller": name,
                    "n_seekers": n_seekers,
                    "parameters": dict(sorted(parameters.items())),
                    "record": record,
                }
                out.write(json.dumps(entry) + "\n")

    def episodes(self, stage: Stage) -> int:
        """The episodes of ``stage`` (at most ``max_episodes``)."""
        return min(stage.episodes, self.max_episodes or stage.episodes)

    @staticmethod
    def defaults(name: str) -> dict[str, Any]:
        """The constructor defaults of ``name``'s tuned parameters."""
        signature = inspect.signature(type(make(name, scenario("patrol", 1))).__init__)
        return {s.parameter: signature.parameters[s.parameter].default for s in STAGES[name]}

    def finish(self, stage: Stage, in_force: dict[str, Any], keys: list[tuple[Any, ...]]) -> Any:
        """Summarise ``stage``'s grid, record it and return the chosen value."""
        incumbent = in_force[stage.parameter]
        reference = self.cache[self.key(stage, in_force)] if incumbent in stage.grid else None
        points = []
        for value, key in zip(stage.grid, keys, strict=True):
            records = sorted(self.cache[key], key=lambda r: r["seed"])
            point = {"value": value, **summarise(records)}
            if reference is not None:
                diff, ci = paired(records, reference, "tracking_error_settled")
                point["settled_minus_incumbent"] = diff
                point["settled_minus_incumbent_ci95"] = ci
            point["eligible"] = point["collision_rate"] <= MAX_COLLISION_RATE
            point["per_episode"] = records
            points.append(point)
        in_grid = incumbent in stage.grid
        chosen = stage.grid[choose(points, stage.grid.index(incumbent) if in_grid else None)]
        self.sections[stage.controller]["stages"].append(
            {
                "parameter": stage.parameter,
                "n_seekers": stage.n_seekers,
                "episodes": self.episodes(stage),
                "seeds": [TUNING_SEED, TUNING_SEED + self.episodes(stage) - 1],
                "fixed": {k: v for k, v in in_force.items() if k != stage.parameter},
                "incumbent": incumbent,
                "chosen": chosen,
                "points": points,
            }
        )
        return chosen


# ------------------------------------------------------------------------------ output
SEED_RULE = """\
## The seed rule

Tuning and selection (hand-set parameters of the controllers, the particle filter's settings in
`benchmarks/belief_study.py`, checkpoint selection of the learned seekers) use seeds 10,000 and
up only; evaluation (`multiseek compare`, `multiseek bound-check`, the README's and `docs/`'s
tables) uses seeds 0-99. No parameter is chosen by looking at figures on seeds 0-99. The
controller parameters below were re-tuned under this rule (issue 17): the values chosen earlier
had been compared on the evaluation seeds.
"""


NOT_TUNED = """\
## Not tuned here, and why

- `hover`, `random`: no parameters (`random` draws uniform actions from its own generator).
- `circle` `clockwise` (a symmetry of the patrol: either direction meets the same 8 paths
  mirrored); the phase-keeping speed floor 0.2 and the team of three or more at `360 / m`
  degrees (no team of three is in the compare tables).
- `greedy` `samples` (K = 16 readings per action: Monte Carlo accuracy against decision time,
  chosen for the 30 ms decision budget), `exact_rows` and `sweeps` (how the joint action is
  searched, not what it optimises).
- `mpc` `max_iter` 60 and Ipopt's tolerances (solver settings: the iteration cap keeps the
  decisions deterministic), `slack_weight` 100 (an exact L1 penalty: large enough that the
  constraints hold whenever they can), `effort_weight` 1e-3 (a regulariser), `max_standoff` 40 m
  and `restart_every` 3 (a cap and a restart period, kept for the decision budget).
- The scenario's defaults (`multiseek.config.ScenarioConfig`) are the paper's or SPEC's
  (area, speeds, sensor, the filter's predict noise, `safe_distance`, the settle phase and
  localise threshold); the particle filter's `regularisation_bandwidth` and
  `outlier_probability` were tuned on seeds 10,000+ in `benchmarks/belief_study.py`
  (docs/belief.md).
"""


def _cell(value: float | None, ci: list[float] | None, scale: float = 1.0, unit: str = "") -> str:
    if value is None:
        return "-"
    if ci is None:
        return f"{scale * value:.3g}{unit}"
    return f"{scale * value:.3g} [{scale * ci[0]:.3g}, {scale * ci[1]:.3g}]{unit}"


def markdown(report: dict[str, Any]) -> str:
    """docs/tuning.md from the JSON ``report``."""
    lines = [
        "# Tuning the controllers' parameters (seeds 10,000+)",
        "",
        "Written by `benchmarks/tune_controllers.py` (with `docs/tuning.json`, which also holds",
        "every episode's figures). Command:",
        "",
        f"    {report['command']}",
        "",
        SEED_RULE,
        "## Method",
        "",
        "Patrol target, default filter (regularised particle filter, 2,000 particles), discrete",
        "actions; each grid value runs on the same episodes (seeds from 10,000, common random",
        "numbers) through `multiseek.rollout` with `baselines.base.make(name, config, **values)`,",
        "the metrics of `multiseek compare`: settled error = mean tracking error over steps",
        "26-100 (m), collisions = share of steps with a seeker within 15 m of the target, both",
        "as mean [95 % CI]; 'vs in force' = the paired per-episode difference of settled error",
        "against the value in force when the stage began (m, mean [95 % CI]). Single-seeker",
        "parameters with one seeker; team parameters (phase spacing, separation) with two.",
        "",
        f"Rule: {report['rule']}",
        "",
        *([report["notes"], ""] if report.get("notes") else []),
        "## Summary",
        "",
        "Each stage ran on the seeds from 10,000 shown (greedy and the mpc on fewer episodes",
        "than 100: 1-3 s and 1 s of CPU per episode, on a shared 2-core machine).",
        "",
        "| controller | parameter | before | chosen | seekers | episodes |",
        "|---|---|---|---|---|---|",
    ]
    for name, section in report["controllers"].items():
        for stage in section["stages"]:
            before = section["defaults"][stage["parameter"]]
            mark = "" if stage["chosen"] == before else " (changed)"
            lines.append(
                f"| {name} | `{stage['parameter']}` | {before} | {stage['chosen']}{mark} | "
                f"{stage['n_seekers']} | {stage['episodes']} (seeds {stage['seeds'][0]}-"
                f"{stage['seeds'][1]}) |"
            )
    missing = [
        f"`{name}` `{stage.parameter}` ({stage.n_seekers} seeker"
        f"{'s' if stage.n_seekers > 1 else ''}, grid {list(stage.grid)})"
        for name, stages in STAGES.items()
        for stage in stages
        if not any(
            done["parameter"] == stage.parameter
            for done in report["controllers"].get(name, {}).get("stages", [])
        )
    ]
    if missing:
        lines += [
            "",
            "Stages of `STAGES` not in this record (their defaults stand as they were): "
            + "; ".join(missing)
            + ".",
        ]
    lines += ["", NOT_TUNED]
    for name, section in report["controllers"].items():
        lines += ["", f"## {name}", ""]
        for stage in section["stages"]:
            fixed = ", ".join(f"{k}={v}" for k, v in stage["fixed"].items())
            lines += [
                f"### `{stage['parameter']}` ({stage['n_seekers']} seeker"
                f"{'s' if stage['n_seekers'] > 1 else ''}, {stage['episodes']} episodes, "
                f"seeds {stage['seeds'][0]}-{stage['seeds'][1]})",
                "",
                f"Fixed: {fixed}. In force before: {stage['incumbent']}; chosen: "
                f"**{stage['chosen']}**.",
                "",
                "| value | settled (m) | vs in force (m) | collisions | paper T2 (m) | localised |",
                "|---|---|---|---|---|---|",
            ]
            for p in stage["points"]:
                value = f"**{p['value']}**" if p["value"] == stage["chosen"] else f"{p['value']}"
                lines.append(
                    "| "
                    + " | ".join(
                        [
                            value,
                            _cell(p["tracking_error_settled"], p["tracking_error_settled_ci95"]),
                            _cell(
                                p.get("settled_minus_incumbent"),
                                p.get("settled_minus_incumbent_ci95"),
                            ),
                            _cell(p["collision_rate"], p["collision_rate_ci95"], 100.0, " %"),
                            _cell(p["paper_settled_error"], None),
                            f"{100 * p['localized_fraction']:.0f} %",
                        ]
                    )
                    + " |"
                )
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--controllers",
        nargs="+",
        default=["circle", "mpc", "greedy"],
        choices=list(STAGES),
        help="the controllers to tune, the first first when the workers are short",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--max-episodes", type=int, default=None, help="cap every stage's episodes (a smoke run)"
    )
    parser.add_argument(
        "--cache", type=Path, default=None, help="JSON lines of finished episodes (resumable)"
    )
    parser.add_argument("--json", type=Path, default=DOCS / "tuning.json")
    parser.add_argument("--markdown", type=Path, default=DOCS / "tuning.md")
    parser.add_argument(
        "--render", action="store_true", help="only write the markdown from the JSON"
    )
    arguments = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(arguments)
    if args.render:
        args.markdown.write_text(markdown(json.loads(args.json.read_text())))
        return
    report: dict[str, Any] = {"controllers": {}}
    if args.json.exists():
        report = json.loads(args.json.read_text())
    earlier = dict(report.get("controllers", {}))
    report.pop("notes", None)  # a note describes one record, not the next run

    def write(sections: dict[str, dict[str, Any]]) -> None:
        """The JSON and the markdown with the stages finished so far."""
        report.update(
            {
                "rule": RULE,
                "max_collision_rate": MAX_COLLISION_RATE,
                "tuning_seed": TUNING_SEED,
                "target": "patrol",
                "command": " ".join(["PYTHONPATH=$PWD python", SCRIPT, *arguments]),
            }
        )
        merged = {**earlier, **sections}
        report["controllers"] = {name: merged[name] for name in STAGES if name in merged}
        args.json.write_text(json.dumps(report, indent=1) + "\n")
        args.markdown.write_text(markdown(report))

    tuner = Tuner(args.controllers, args.workers, args.max_episodes, args.cache, write)
    write(tuner.run())
    print(f"wrote {args.json} and {args.markdown}")


if __name__ == "__main__":
    main()
