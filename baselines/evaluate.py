"""Controllers on common episodes: metrics, a table, JSON and a plot (``multiseek compare``).

Episode ``k`` uses seed ``seed + k`` for every controller (common random numbers), so the
controllers meet the same targets, the same sensor noise and the same filter noise. Episodes are
spread over worker processes.

Statistics: every metric is reported as the mean over episodes with its normal-approximation
95 % interval (``<metric>_ci95``, ``multiseek.metrics.summarize_episodes``), the share of
episodes that localised beside ``time_to_localize`` (which averages only those), and a
``per_episode`` record of each episode; ``paired_differences`` (``--vs NAME``) gives each
controller's mean per-episode difference against one controller, with the normal-approximation
95 % interval of that mean (paired by seed: the common random numbers make it tight).

``path_information``: ``sqrt(trace)`` of the position block of the *conditional* PCRB along
the flown seeker path and the true target path (``multiseek.bounds``), averaged over the
settled steps, metres. A figure of the path's geometry, **not a lower bound** on the error
(it ignores the walls and the velocity box the filter knows, and conditions on the true path);
the bound that holds by construction is ``multiseek bound-check`` (``baselines.bound_check``).
For the patrol target, the ``optimised_path_geometry`` row is the same figure for the seeker
path that an offline optimiser that knows the true target path finds (``multiseek.floor``, a
local optimum): a geometry reference, not the best any seeker can reach.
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

from baselines.base import Controller, available, make, name_problem
from baselines.render_episode import scenario, target_policies
from multiseek.bounds import episode_bound_settled
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import METRIC_NAMES, mean_interval, summarize_episodes
from multiseek.rollout import rollout, step_ms_per_seeker

MEAN_METRICS = (
    "tracking_error",
    "tracking_error_settled",
    "paper_settled_error",
    "collision_rate",
    "average_cost",
)
#: the metrics of each ``per_episode`` record (with ``seed``, ``localized`` and ``decision_ms``)
EPISODE_METRICS = (*MEAN_METRICS, "time_to_localize")
#: the metrics of ``paired_differences``
PAIRED_METRICS = EPISODE_METRICS
#: the JSON and table name of the optimised-path row (patrol only)
GEOMETRY_ROW = "optimised-path geometry (knows the true path)"
CHUNK = 10  # episodes per task: a controller (an MPC's solver) is built once per chunk


@dataclass
class EpisodeRecord:
    """One episode of one controller: its metrics, decision times (ms) and the path
    information (m, see the module docstring)."""

    seed: int
    metrics: dict[str, Any]
    decision_ms: list[float]
    path_information: float | None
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
    #: the collision weight each controller was trained with (learned ones; None otherwise)
    trained_collision_weight: dict[str, float | None] = field(default_factory=dict)

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per controller: the mean of each metric over episodes, its standard error and
        95 % interval (``<metric>_se``, ``<metric>_ci95``), ``time_to_localize`` over the
        episodes that localised (null if none) and ``localized_fraction``, median
        ``decision_ms``, ``path_information`` and the ``per_episode`` records."""
        out: dict[str, dict[str, Any]] = {}
        for name, recs in self.records.items():
            row: dict[str, Any] = {}
            episodes = summarize_episodes([r.metrics for r in recs], METRIC_NAMES)
            for m in (*MEAN_METRICS, "time_to_localize"):
                metric = episodes.metrics[m]
                row[m] = metric.mean
                se = metric.se
                if m in MEAN_METRICS:
                    se = se or 0.0  # 0 for a single episode
                row[f"{m}_se"] = se
                row[f"{m}_ci95"] = None if metric.ci95 is None else list(metric.ci95)
            row["localized_fraction"] = episodes.localized_fraction
            times = [t for r in recs for t in r.decision_ms]
            row["decision_ms"] = float(np.median(times)) if times else None
            row["decision_ms_p90"] = float(np.percentile(times, 90)) if times else None
            cpu = [t for r in recs for t in r.decision_cpu_ms]
            row["decision_cpu_ms"] = float(np.median(cpu)) if cpu else None
            fallbacks = [r.fallbacks for r in recs if r.fallbacks is not None]
            if fallbacks:
                row["fallbacks"] = int(sum(fallbacks))
            info = [r.path_information for r in recs if r.path_information is not None]
            if info:
                row["path_information"] = float(np.mean(info))
            row.update(self.extras.get(name, {}))
            row["trained_collision_weight"] = self.trained_collision_weight.get(name)
            row["collision_weight"] = self.config.collision_weight  # of avg cost
            row["per_episode"] = [episode_record(r) for r in recs]
            out[name] = row
        return out

    def to_json(self, vs: str | None = None) -> dict[str, Any]:
        """SPEC 7's JSON: ``{"episodes", "target", "seed", "config", "results",
        "optimised_path_geometry"}``; with ``vs``, each other controller's row gains
        ``"paired": {"vs": vs, <metric>: mean difference, <metric>_ci95: [low, high], ...}``
        (``paired_differences``)."""
        results = self.summary()
        if vs is not None:
            for name, paired in paired_differences(self, vs).items():
                results[name]["paired"] = paired
        geometry = None
        if self.floor is not None:
            geometry = {
                "name": GEOMETRY_ROW,
                "path_information": self.floor,
                "note": "sqrt(trace) of the conditional PCRB along an offline-optimised seeker "
                "path that knows the true target path (a local optimum); not a lower bound",
            }
        return {
            "episodes": self.episodes,
            "target": self.target,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "optimised_path_geometry": geometry,
            "results": results,
        }


def episode_record(record: EpisodeRecord) -> dict[str, Any]:
    """The ``per_episode`` entry of one episode: ``seed``, the metrics of ``EPISODE_METRICS``
    (``time_to_localize`` null where it never localised), ``localized`` and ``decision_ms``
    (the median of the episode's decisions, null without any)."""
    out: dict[str, Any] = {"seed": record.seed}
    out.update({m: record.metrics[m] for m in EPISODE_METRICS})
    out["localized"] = record.metrics["time_to_localize"] is not None
    out["decision_ms"] = float(np.median(record.decision_ms)) if record.decision_ms else None
    return out


def paired_differences(result: ComparisonResult, vs: str) -> dict[str, dict[str, Any]]:
    """Each controller's paired differences against controller ``vs`` (not itself): per
    metric of ``PAIRED_METRICS``, the mean over seeds of ``metric(controller) - metric(vs)``
    and the normal-approximation 95 % interval of that mean (``mean +- 1.96 sd / sqrt(n)``,
    null for one pair), over the seeds where both values are defined; ``<metric>_n`` pairs."""
    if vs not in result.records:
        raise ValueError(
            f"--vs {vs!r} is not one of the compared controllers {list(result.records)}"
        )
    reference = {r.seed: r.metrics for r in result.records[vs]}
    out: dict[str, dict[str, Any]] = {}
    for name, recs in result.records.items():
        if name == vs:
            continue
        row: dict[str, Any] = {"vs": vs}
        for m in PAIRED_METRICS:
            diffs = np.array(
                [
                    r.metrics[m] - reference[r.seed][m]
                    for r in recs
                    if r.seed in reference
                    and r.metrics[m] is not None
                    and reference[r.seed][m] is not None
                ],
                dtype=np.float64,
            )
            summary = mean_interval(diffs)
            row[m] = summary.mean
            row[f"{m}_ci95"] = None if summary.ci95 is None else list(summary.ci95)
            row[f"{m}_n"] = summary.n
        out[name] = row
    return out


#: the order of the table when every available controller runs
PREFERRED_ORDER = ("hover", "random", "circle", "greedy", "mpc", "dqn", "ddpg", "td3", "rllib")


#: what building a controller or the evasive target raises when it is unavailable: a missing
#: package (ImportError), a missing or unreadable model file (OSError), a model that does not
#: fit the scenario, an unsupported action mode or a bad setting (ValueError). Anything else is
#: a bug and propagates with its traceback.
UNAVAILABLE: tuple[type[Exception], ...] = (ImportError, OSError, ValueError)


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0] if text else type(err).__name__


def build_controller(
    name: str, config: ScenarioConfig, seed: int | None = None, **settings: Any
) -> Controller:
    """The controller ``name`` for ``config`` (``settings``: its constructor's keyword
    arguments); a one-line ValueError with the reason (unknown name, a missing model or
    package, an unsupported action mode, a bad setting: ``UNAVAILABLE``) if it can't be built;
    any other exception (a bug in the controller) propagates as it is. ``NAME=PATH``
    is controller ``NAME`` flying the model file ``PATH`` (a learned controller's ``path``:
    ``td3=runs/td3/td3.zip``, ``mappo=runs/team/team.pt``)."""
    problem = name_problem(name)  # make's own refusal, not wrapped as "unavailable"
    if problem is not None:
        raise ValueError(problem)
    try:
        return make(name, config, seed=seed, **settings)
    except UNAVAILABLE as err:
        raise ValueError(f"controller {name!r} is unavailable: {_one_line(err)}") from err


def trained_collision_weight(controller: Controller) -> float | None:
    """The ``collision_weight`` of the scenario a learned controller was trained on (its
    sidecar's ``config``); None for a controller that was not trained."""
    train_config = getattr(controller, "train_config", None)
    weight = getattr(train_config, "collision_weight", None)
    return None if weight is None else float(weight)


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


def check_controllers(controllers: Sequence[str], config: ScenarioConfig) -> None:
    """Fail at once, before any episode: at least one controller, none named twice (one row
    each), every one buildable for ``config`` (``build_controller``'s ValueError)."""
    if not controllers:
        raise ValueError("no controllers given")
    duplicates = sorted({n for n in controllers if list(controllers).count(n) > 1})
    if duplicates:
        raise ValueError(f"controllers named twice: {', '.join(duplicates)}")
    for name in controllers:
        build_controller(name, config)


def check_setup(controllers: Sequence[str], config: ScenarioConfig, target: str) -> None:
    """Fail at once, before any episode: every controller (``check_controllers``) and the
    target must be buildable."""
    check_controllers(controllers, config)
    if target == "evasive":
        try:
            target_policies(MultiSeekEnv(config=config), target)
        except UNAVAILABLE as err:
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


def _path_information(ep: Any, config: ScenarioConfig) -> float:
    """The path information (m, see the module docstring) of the flown episode ``ep``."""
    seekers = np.stack(ep.seekers[1:])  # skip the state at reset
    targets = np.stack(ep.targets[1:])
    return float(episode_bound_settled(seekers, targets, config))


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
        information = _path_information(ep, config)
        trajectory = None
        if seed == first_seed:
            trajectory = {
                "seekers": np.stack(ep.seekers),
                "targets": np.stack(ep.targets),
                "estimates": np.stack(ep.estimates),
                "particles": np.array(env.simulator.belief.particles[0, :, ::4, :2]),
            }
        n = config.n_seekers  # per step and seeker: a team plan is timed at its first call
        records.append(
            EpisodeRecord(
                seed,
                ep.metrics,
                step_ms_per_seeker(ep.decision_ms, n),
                information,
                trajectory,
                decision_cpu_ms=step_ms_per_seeker(timed.cpu_ms, n),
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
        result.trained_collision_weight[name] = trained_collision_weight(
            build_controller(name, config)
        )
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
    ("paper_settled_error", "paper T2 (m)"),
    ("collision_rate", "collisions"),
    ("average_cost", "avg cost"),
    ("localized_fraction", "localised"),
    ("time_to_localize", "localise (steps)"),
    ("decision_ms", "decision (ms)"),
    ("decision_cpu_ms", "CPU (ms)"),
    ("path_information", "path info (m)"),
    ("trained_collision_weight", "trained w_c"),
    ("fallbacks", "fallbacks"),
)
#: the columns shown as mean [95 % interval]
INTERVAL_COLUMNS = (*MEAN_METRICS, "time_to_localize")
#: printed under the table
TABLE_NOTE = (
    "mean [95 % CI] over episodes; 'localise' averages the localised episodes only "
    "('localised' is their share); 'paper T2' = error summed over steps 26-100 / 100 (the "
    "paper's Table 2); 'path info' = sqrt(trace) of the conditional PCRB along the flown path, "
    "a geometry figure, not a lower bound (see multiseek bound-check); 'trained w_c' = the "
    "collision weight a learned row was trained with ('avg cost' uses the scenario's)"
)


def _with_interval(value: Any, ci: Any, scale: float = 1.0, unit: str = "") -> Any:
    if value is None:
        return None
    if ci is None:
        return f"{scale * value:.3g}{unit}"
    return f"{scale * value:.3g} [{scale * ci[0]:.3g}, {scale * ci[1]:.3g}]{unit}"


def table_rows(result: ComparisonResult) -> tuple[list[str], list[list[Any]]]:
    """The columns and rows of the comparison table (the optimised-path geometry first, when
    there is one): means with their 95 % intervals."""
    columns = ["controller", *(label for _, label in TABLE_COLUMNS)]
    rows: list[list[Any]] = []
    if result.floor is not None:
        cells = [result.floor if key == "path_information" else None for key, _ in TABLE_COLUMNS]
        rows.append([GEOMETRY_ROW, *cells])
    for name, row in result.summary().items():
        cells = []
        for key, _ in TABLE_COLUMNS:
            value = row.get(key)
            if key == "collision_rate":
                value = _with_interval(value, row.get(f"{key}_ci95"), 100.0, " %")
            elif key == "localized_fraction" and value is not None:
                value = f"{100 * value:.0f} %"
            elif key in INTERVAL_COLUMNS:
                value = _with_interval(value, row.get(f"{key}_ci95"))
            cells.append(value)
        rows.append([name, *cells])
    return columns, rows


def paired_table_rows(result: ComparisonResult, vs: str) -> tuple[list[str], list[list[Any]]]:
    """Columns and rows of the paired differences against ``vs`` (mean [95 % interval])."""
    labels = dict(TABLE_COLUMNS)
    columns = ["controller", *(f"{labels[m]} - {vs}" for m in PAIRED_METRICS)]
    rows = []
    for name, row in paired_differences(result, vs).items():
        cells = []
        for m in PAIRED_METRICS:
            if m == "collision_rate":
                cells.append(_with_interval(row[m], row[f"{m}_ci95"], 100.0, " %"))
            else:
                cells.append(_with_interval(row[m], row[f"{m}_ci95"]))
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
    """Bars of each SPEC 4 metric (the mean over episodes, whiskers of its 95 % interval,
    mean +- 1.96 standard errors) above one trajectory panel per controller in the style of
    the paper's Figure 1: the first episode (seed ``seed``), the seekers' paths, their last
    poses as chevrons, the true target's path (red dots) and last position (red x), the final
    estimate (blue +) and particles."""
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
        errors = np.zeros((2, len(names)))  # below, above the mean: the 95 % interval
        for i, n in enumerate(names):
            interval = summary[n].get(f"{key}_ci95")
            if interval is not None and np.isfinite(values[i]):
                errors[:, i] = values[i] - interval[0], interval[1] - values[i]
        ax.bar(range(len(names)), values, yerr=errors, color=colours, capsize=3)
        ax.set_xticks(range(len(names)), names, rotation=45, fontsize=8)
        ax.set_title(f"{label}, 95 % CI", fontsize=9)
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
