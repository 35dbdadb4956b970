"""Controllers on common episodes: metrics, a table, JSON and a plot (``multiseek compare``).

Episode ``k`` uses seed ``seed + k`` for every controller (common random numbers), so the
controllers meet the same targets, the same sensor noise and the same filter noise. Episodes are
spread over worker processes. Beside the SPEC 4 metrics each controller gets the posterior
Cramér-Rao bound of its flown trajectories (``multiseek.bounds``) and its efficiency (settled
error over settled bound); for the patrol target the optimised floor of the scenario
(``multiseek.floor``) is the first row.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from baselines.base import Controller, available, make
from baselines.render_episode import scenario, target_policies
from multiseek.bounds import episode_bound_settled, episode_bound_validity
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import summarize_episodes
from multiseek.rollout import rollout

MEAN_METRICS = ("tracking_error", "tracking_error_settled", "collision_rate", "average_cost")
CHUNK = 10  # episodes per task: a controller (an MPC's solver) is built once per chunk


@dataclass
class EpisodeRecord:
    """One episode of one controller: its metrics, decision times and bound."""

    seed: int
    metrics: dict[str, Any]
    decision_ms: list[float]
    bound_settled: float | None
    bound_validity: float | None
    trajectory: dict[str, np.ndarray] | None = None  # the first episode only, for the plot
    #: CPU time of the deciding thread per decision (ms): what the controller itself costs,
    #: without the waits a loaded machine adds to the wall-clock ``decision_ms``
    decision_cpu_ms: list[float] = field(default_factory=list)
    #: solver fallbacks in the episode (controllers with a ``fallbacks`` counter, e.g. mpc)
    fallbacks: int | None = None


@dataclass
class ComparisonResult:
    """All episodes of every controller, and the scenario they ran on."""

    config: ScenarioConfig
    target: str
    episodes: int
    seed: int
    records: dict[str, list[EpisodeRecord]] = field(default_factory=dict)
    extras: dict[str, dict[str, Any]] = field(default_factory=dict)
    floor: float | None = None

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per controller: the mean of each metric over episodes (and its standard error),
        ``time_to_localize`` over the episodes that localised (null if none),
        ``localized_fraction``, median ``decision_ms``, ``bound_settled`` and ``efficiency``."""
        out: dict[str, dict[str, Any]] = {}
        for name, recs in self.records.items():
            row: dict[str, Any] = {}
            episodes = summarize_episodes([r.metrics for r in recs])
            for m in MEAN_METRICS:
                row[m] = episodes.metrics[m].mean
                row[f"{m}_se"] = episodes.metrics[m].se or 0.0  # 0 for a single episode
            row["time_to_localize"] = episodes.metrics["time_to_localize"].mean
            row["time_to_localize_se"] = episodes.metrics["time_to_localize"].se
            row["localized_fraction"] = episodes.localized_fraction
            times = [t for r in recs for t in r.decision_ms]
            row["decision_ms"] = float(np.median(times)) if times else None
            row["decision_ms_p90"] = float(np.percentile(times, 90)) if times else None
            cpu = [t for r in recs for t in r.decision_cpu_ms]
            row["decision_cpu_ms"] = float(np.median(cpu)) if cpu else None
            fallbacks = [r.fallbacks for r in recs if r.fallbacks is not None]
            if fallbacks:
                row["fallbacks"] = int(sum(fallbacks))
            bounds = [r.bound_settled for r in recs if r.bound_settled is not None]
            if bounds:
                row["bound_settled"] = float(np.mean(bounds))
                row["efficiency"] = row["tracking_error_settled"] / row["bound_settled"]
                validity = [r.bound_validity for r in recs if r.bound_validity is not None]
                row["bound_validity"] = float(np.mean(validity)) if validity else None
            row.update(self.extras.get(name, {}))
            out[name] = row
        return out

    def to_json(self) -> dict[str, Any]:
        """SPEC 7's JSON: ``{"episodes", "target", "config", "results", "floor"}``."""
        return {
            "episodes": self.episodes,
            "target": self.target,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "floor": None if self.floor is None else {"bound_settled": self.floor},
            "results": self.summary(),
        }


#: the order of the table when every available controller runs
PREFERRED_ORDER = ("hover", "random", "circle", "greedy", "mpc", "dqn", "ddpg", "td3", "rllib")


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0] if text else type(err).__name__


def build_controller(name: str, config: ScenarioConfig, seed: int | None = None) -> Controller:
    """The controller ``name`` for ``config``; a one-line ValueError with the reason (unknown
    name, a missing model or package, an unsupported action mode) if it can't be built."""
    if name not in available():
        raise ValueError(f"unknown controller {name!r}; available: {', '.join(available())}")
    try:
        return make(name, config, seed=seed)
    except Exception as err:
        raise ValueError(f"controller {name!r} is unavailable: {_one_line(err)}") from err


def buildable_controllers(config: ScenarioConfig) -> tuple[list[str], dict[str, str]]:
    """Every registered controller that can be built for ``config`` (the preferred order
    first, then the others by name), and the reason of each one that cannot."""
    names = [n for n in PREFERRED_ORDER if n in available()]
    names += [n for n in available() if n not in PREFERRED_ORDER]
    ok, skipped = [], {}
    for name in names:
        try:
            build_controller(name, config)
        except ValueError as err:
            skipped[name] = str(err)
            continue
        ok.append(name)
    return ok, skipped


def check_setup(controllers: Sequence[str], config: ScenarioConfig, target: str) -> None:
    """Fail at once, before any episode: every controller and the target must be buildable."""
    if not controllers:
        raise ValueError("no controllers given")
    duplicates = sorted({n for n in controllers if list(controllers).count(n) > 1})
    if duplicates:
        raise ValueError(f"controllers named twice: {', '.join(duplicates)}")
    for name in controllers:
        build_controller(name, config)
    if target == "evasive":
        try:
            target_policies(MultiSeekEnv(config=config), target)
        except Exception as err:
            raise ValueError(f"the evasive target is unavailable: {_one_line(err)}") from err


class _TimedPolicy:
    """A controller whose decisions are also timed in thread CPU time (ms)."""

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.cpu_ms: list[float] = []

    def reset(self, seed: int | None = None) -> None:
        self.controller.reset(seed)

    def __call__(self, observation: Any, view: Any) -> Any:
        t0 = time.thread_time()
        action = self.controller(observation, view)
        self.cpu_ms.append(1e3 * (time.thread_time() - t0))
        return action


def _episode_bound(ep: Any, config: ScenarioConfig) -> tuple[float, float]:
    """The settled bound (m) and its validity over the flown trajectories of episode ``ep``."""
    seekers = np.stack(ep.seekers[1:])  # skip the state at reset
    targets = np.stack(ep.targets[1:])
    return (
        float(episode_bound_settled(seekers, targets, config)),
        float(episode_bound_validity(seekers, targets, config)),
    )


def run_chunk(
    name: str, target: str, config: ScenarioConfig, seeds: Sequence[int], first_seed: int
) -> tuple[str, list[EpisodeRecord], dict[str, Any]]:
    """Episodes ``seeds`` of controller ``name`` (a worker's task)."""
    try:  # one thread per worker: the workers already fill the cores
        import torch

        torch.set_num_threads(1)
    except ImportError:  # the learned controllers' extra is optional
        pass
    env = MultiSeekEnv(config=config)
    controller = build_controller(name, config)
    timed = _TimedPolicy(controller)
    policies: dict[str, Any] = dict.fromkeys(env.seekers, timed)
    policies.update(target_policies(env, target))
    records = []
    for seed in seeds:
        timed.cpu_ms = []
        ep = rollout(env, policies, seed=seed, record=True)
        counter = getattr(controller, "fallbacks", None)
        fallbacks = int(counter) if counter is not None else None  # reset by each episode
        bound, validity = _episode_bound(ep, config)
        trajectory = None
        if seed == first_seed:
            trajectory = {
                "seekers": np.stack(ep.seekers),
                "targets": np.stack(ep.targets),
                "estimates": np.stack(ep.estimates),
                "particles": np.array(env.simulator.belief.particles[0, :, ::4, :2]),
            }
        records.append(
            EpisodeRecord(
                seed,
                ep.metrics,
                ep.decision_ms,
                bound,
                validity,
                trajectory,
                decision_cpu_ms=timed.cpu_ms,
                fallbacks=fallbacks,
            )
        )
    return name, records, {}


def compare(
    controllers: Sequence[str],
    episodes: int = 100,
    seed: int = 0,
    target: str = "patrol",
    n_seekers: int = 1,
    workers: int | None = None,
    floor: bool = True,
    progress: bool = True,
    config: ScenarioConfig | None = None,
) -> ComparisonResult:
    """Run every controller on episodes ``seed .. seed + episodes - 1``."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes <= 0:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if workers is not None and (isinstance(workers, bool) or workers <= 0):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    config = config or scenario(target, n_seekers)
    check_setup(controllers, config, target)
    result = ComparisonResult(config, target, episodes, seed)
    seeds = list(range(seed, seed + episodes))
    tasks = [
        (name, seeds[k : k + CHUNK]) for name in controllers for k in range(0, episodes, CHUNK)
    ]
    workers = workers or min(2, os.cpu_count() or 1)
    bar = tqdm(total=episodes * len(controllers), desc="compare", disable=not progress)
    collected: dict[str, list[EpisodeRecord]] = {name: [] for name in controllers}
    if workers <= 1:
        outputs = (run_chunk(n, target, config, s, seed) for n, s in tasks)
        for name, recs, extras in outputs:
            collected[name].extend(recs)
            _merge(result.extras.setdefault(name, {}), extras)
            bar.update(len(recs))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = [pool.submit(run_chunk, n, target, config, s, seed) for n, s in tasks]
            for fut in as_completed(futures):
                name, recs, extras = fut.result()
                collected[name].extend(recs)
                _merge(result.extras.setdefault(name, {}), extras)
                bar.update(len(recs))
    bar.close()
    for name in controllers:
        result.records[name] = sorted(collected[name], key=lambda r: r.seed)
    if floor and target == "patrol":
        from multiseek.floor import cached_patrol_floor

        result.floor = float(cached_patrol_floor(config).value)
    return result


def _merge(into: dict[str, Any], extras: dict[str, Any]) -> None:
    for k, v in extras.items():
        into[k] = into.get(k, 0) + v


# ------------------------------------------------------------------------------ output
TABLE_COLUMNS = (
    ("tracking_error", "error (m)"),
    ("tracking_error_settled", "settled (m)"),
    ("collision_rate", "collisions"),
    ("average_cost", "avg cost"),
    ("time_to_localize", "localise (steps)"),
    ("decision_ms", "decision (ms)"),
    ("decision_cpu_ms", "CPU (ms)"),
    ("bound_settled", "bound (m)"),
    ("efficiency", "efficiency"),
    ("fallbacks", "fallbacks"),
)


def table_rows(result: ComparisonResult) -> tuple[list[str], list[list[Any]]]:
    """The columns and rows of the comparison table (the floor first, when there is one)."""
    columns = ["controller", *(label for _, label in TABLE_COLUMNS)]
    rows: list[list[Any]] = []
    if result.floor is not None:
        floor_cells = [result.floor if key == "bound_settled" else None for key, _ in TABLE_COLUMNS]
        rows.append(["floor (optimised)", *floor_cells])
    for name, row in result.summary().items():
        cells: list[Any] = []
        for key, _ in TABLE_COLUMNS:
            value = row.get(key)
            if key == "collision_rate" and value is not None:
                value = f"{100 * value:.1f} %"
            cells.append(value)
        rows.append([name, *cells])
    return columns, rows


BAR_PANELS = (
    ("tracking_error_settled", "settled error (m)"),
    ("tracking_error", "tracking error (m)"),
    ("collision_rate", "collision rate"),
    ("average_cost", "average cost"),
    ("time_to_localize", "time to localise (steps)"),
)


def plot(result: ComparisonResult, path: Path) -> None:
    """Bars of each SPEC 4 metric (mean over episodes, standard-error bars; the settled error
    with the optimised floor when there is one) above one trajectory panel per controller in
    the style of the paper's Figure 1: the first episode (seed ``seed``), the seekers' paths,
    their last poses as chevrons, the true target's path (red dots) and last position (red x),
    the final estimate (blue +) and particles."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from multiseek.render import SEEKER_COLOURS, draw_scene

    summary = result.summary()
    names = list(summary)
    per_row = min(max(len(names), 1), 4)
    rows = math.ceil(len(names) / per_row)
    fig = Figure(figsize=(max(13.0, 3.3 * per_row), 3.6 + 3.4 * rows), layout="constrained")
    subfigures = np.asarray(fig.subfigures(2, 1, height_ratios=[3.6, 3.4 * rows])).ravel()
    top, bottom = subfigures[0], subfigures[1]
    colours = [f"C{i}" for i in range(len(names))]
    for ax, (key, label) in zip(top.subplots(1, len(BAR_PANELS)), BAR_PANELS, strict=True):
        values = [summary[n][key] if summary[n][key] is not None else np.nan for n in names]
        errors = [summary[n].get(f"{key}_se") or 0.0 for n in names]
        ax.bar(range(len(names)), values, yerr=errors, color=colours, capsize=3)
        if key == "tracking_error_settled" and result.floor is not None:
            ax.axhline(result.floor, color="k", ls="--", lw=1, label="floor")
            ax.legend(fontsize=7)
        ax.set_xticks(range(len(names)), names, rotation=45, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.tick_params(axis="y", labelsize=7)
    axes = np.atleast_1d(bottom.subplots(rows, per_row, squeeze=False)).ravel()
    for ax in axes[len(names) :]:
        ax.set_axis_off()
    for ax, name in zip(axes, names, strict=False):
        traj = next((r.trajectory for r in result.records[name] if r.trajectory), None)
        if traj is None:
            ax.set_axis_off()
            continue
        seekers, targets = traj["seekers"], traj["targets"]
        for i in range(seekers.shape[1]):
            colour = SEEKER_COLOURS[i % len(SEEKER_COLOURS)]
            ax.plot(seekers[:, i, 1], seekers[:, i, 0], "-", color=colour, lw=0.6, alpha=0.5)
        for j in range(targets.shape[1]):
            ax.plot(targets[:, j, 1], targets[:, j, 0], ":", color="red", lw=1)
        settled = summary[name]["tracking_error_settled"]
        draw_scene(
            ax,
            area=result.config.area_size,
            particles=traj["particles"],
            seeker_history=list(seekers[-12:]),
            targets=targets[-1],
            estimates=traj["estimates"][-1],
            title=f"{name}: seed {result.seed}, mean settled {settled:.1f} m",
        )
        ax.tick_params(labelsize=6)
        ax.xaxis.label.set_fontsize(7)
        ax.yaxis.label.set_fontsize(7)
    fig.suptitle(
        f"{result.episodes} episodes, {result.target} target, seeds {result.seed}.."
        f"{result.seed + result.episodes - 1}",
        fontsize=10,
    )
    fig.savefig(path, dpi=110)
