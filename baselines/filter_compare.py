"""The particle filters, the EKF and the UKF on the same measurement stream of the same episodes.

A controller (default ``circle``) flies on the env's particle filter; every episode's
readings (seeker poses and bearings) are then fed to every standalone filter of ``FILTERS``
(name -> factory): ``particle`` (the config's particle filter, seeded with the env's belief
seed: it reproduces the env's belief exactly, the deviation is reported), ``regularised``
(``particle_filter="regularised"``, the default filter until 2026-12-22), ``bootstrap`` (the
paper's bootstrap filter: ``particle_filter="bootstrap"``, ``resample_ess = 1``, resampling
every step, no jitter, no outlier floor),
``particle_50k`` (a 50,000-particle reference), ``ekf`` (``BearingEKF``) and ``ukf``
(``BearingUKF``). Episode ``k`` uses seed ``seed + k``.

Figures per filter: ``tracking_error`` and ``tracking_error_settled`` (mean over episodes of
the per-episode mean position error, metres, over all steps and over steps
``settle_steps + 1 ..``), ``nees_in_bounds`` (fraction of all steps whose **position NEES**
``e^T P_pos^-1 e``, 2 degrees of freedom, lies inside the two-sided 95 % chi-square bounds
``[0.0506, 7.38]``; 0.95 for a consistent filter), ``nees_median``, ``update_us`` (median
microseconds of one filter step, predict plus update and resample), ``resets`` (filter
re-initialisations after a divergence or an impossible reading), ``episodes_with_reset`` and
``lost_episodes`` (fraction of episodes whose settled error exceeds ``localize_threshold``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from baselines.base import make
from multiseek.arrays import Floats
from multiseek.belief.ekf import BearingEKF
from multiseek.belief.filters import ParticleFilter
from multiseek.belief.ukf import BearingUKF
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

#: a standalone filter: ``predict(dt)``, ``update(z, seeker_poses)``, ``estimate``, ``cov``
StandaloneFilter = ParticleFilter | BearingEKF | BearingUKF
#: particles of the reference particle filter
REFERENCE_PARTICLES = 50_000
#: name -> factory ``(config, belief_seed) -> filter``, in the order of the reports
FILTERS: dict[str, Callable[[ScenarioConfig, int], StandaloneFilter]] = {
    "particle": lambda config, seed: ParticleFilter(config=config, seed=seed),
    "regularised": lambda config, seed: ParticleFilter(
        config=config.replace(particle_filter="regularised"), seed=seed
    ),
    "bootstrap": lambda config, seed: ParticleFilter(
        config=config.replace(particle_filter="bootstrap", resample_ess=1.0), seed=seed
    ),
    "particle_50k": lambda config, seed: ParticleFilter(
        config=config.replace(n_particles=REFERENCE_PARTICLES), seed=seed
    ),
    "ekf": lambda config, seed: BearingEKF(config=config),
    "ukf": lambda config, seed: BearingUKF(config=config),
}
# two-sided 95 % bounds of a chi-square with 2 dof: F^-1(p) = -2 ln(1 - p)
NEES_DOF = 2
NEES_LOW = -2.0 * math.log(1.0 - 0.025)
NEES_HIGH = -2.0 * math.log(0.025)


@dataclass
class FilterRun:
    """One filter over one episode: per-step error (m), position NEES, step times (us)."""

    error: NDArray[np.float64]
    nees: NDArray[np.float64]
    update_us: NDArray[np.float64]
    resets: int


@dataclass
class Comparison:
    """Per-episode runs of every filter, and the summary figures."""

    config: ScenarioConfig
    controller: str
    seed: int
    runs: dict[str, list[FilterRun]] = field(default_factory=dict)
    particle_deviation_m: float = 0.0

    def errors(self, name: str) -> NDArray[np.float64]:
        """Per-step errors ``(episodes, steps)`` of filter ``name``."""
        return np.array([r.error for r in self.runs[name]])

    def results(self) -> dict[str, dict[str, Any]]:
        """Summary figures per filter (see the module docstring)."""
        c = self.config
        out: dict[str, dict[str, Any]] = {}
        for name, runs in self.runs.items():
            err = self.errors(name)
            settled = err[:, c.settle_steps :] if err.shape[1] > c.settle_steps else err[:, -1:]
            nees = np.concatenate([r.nees for r in runs])
            finite = np.isfinite(nees)
            inside = finite & (nees >= NEES_LOW) & (nees <= NEES_HIGH)
            resets = np.array([r.resets for r in runs])
            settled_mean = settled.mean(axis=1)
            out[name] = {
                "tracking_error": float(err.mean(axis=1).mean()),
                "tracking_error_settled": float(settled_mean.mean()),
                "tracking_error_settled_median": float(np.median(settled_mean)),
                "nees_in_bounds": float(inside.mean()),
                "nees_median": float(np.median(nees[finite])) if finite.any() else None,
                "update_us": float(np.median(np.concatenate([r.update_us for r in runs]))),
                "resets": int(resets.sum()),
                "episodes_with_reset": int((resets > 0).sum()),
                "lost_episodes": float((settled_mean > c.localize_threshold).mean()),
            }
        return out

    def to_json(self) -> dict[str, Any]:
        """``{"episodes", "controller", "seed", "target", "nees", "config", "results"}``."""
        episodes = len(next(iter(self.runs.values()))) if self.runs else 0
        return {
            "episodes": episodes,
            "controller": self.controller,
            "seed": self.seed,
            "target": "+".join(self.config.episode_motions()),
            "nees": {
                "kind": "position",
                "dof": NEES_DOF,
                "bounds": [NEES_LOW, NEES_HIGH],
                "level": 0.95,
            },
            "particle_replay_deviation_m": self.particle_deviation_m,
            "config": self.config.to_dict(),
            "results": self.results(),
        }


def position_nees(state: Floats, cov: Floats, truth: Floats) -> float:
    """``e^T P^-1 e`` of the position error ``e = truth - state[:2]`` under ``cov[:2, :2]``
    (inf when the covariance is singular)."""
    e = np.asarray(truth[:2], dtype=np.float64) - np.asarray(state[:2], dtype=np.float64)
    p = np.asarray(cov[:2, :2], dtype=np.float64)
    try:
        return float(e @ np.linalg.solve(p, e))
    except np.linalg.LinAlgError:
        return math.inf


def run_filter(
    name: str,
    config: ScenarioConfig,
    seekers: NDArray[np.float64],
    z: NDArray[np.float64],
    truth: NDArray[np.float64],
    belief_seed: int,
    factory: Callable[[ScenarioConfig, int], StandaloneFilter] | None = None,
) -> tuple[FilterRun, NDArray[np.float64]]:
    """Filter ``name`` over one episode: seekers ``(K, S, 3)``, readings ``(K, S)``, true targets
    ``(K, 2+)``. Returns the run and the estimates ``(K, 4)``. ``factory`` builds a filter
    that is not one of ``FILTERS`` (``name`` then only labels it)."""
    if factory is None and name not in FILTERS:
        raise ValueError(f"filter must be one of {tuple(FILTERS)}, got {name!r}")
    f = (factory or FILTERS[name])(config, belief_seed)
    steps = z.shape[0]
    error = np.empty(steps)
    nees = np.empty(steps)
    times = np.empty(steps)
    est = np.empty((steps, 4))
    resets = 0
    for k in range(steps):
        t0 = time.perf_counter()
        f.predict(config.dt)
        resets += int(f.update(z[k], seekers[k]))
        times[k] = 1e6 * (time.perf_counter() - t0)
        est[k] = f.estimate
        error[k] = float(np.linalg.norm(truth[k, :2] - est[k, :2]))
        nees[k] = position_nees(est[k], f.cov, truth[k])
    return FilterRun(error, nees, times, resets), est


def compare_filters(
    controller: str = "circle",
    episodes: int = 50,
    seed: int = 0,
    config: ScenarioConfig | None = None,
    progress: bool = True,
) -> Comparison:
    """Run ``episodes`` episodes of ``controller`` on the particle-filter env and feed the
    readings of each to every filter of ``FILTERS`` (see the module docstring)."""
    if episodes < 1:
        raise ValueError(f"episodes must be positive, got {episodes}")
    cfg = (config or ScenarioConfig()).replace(belief="particle")
    if cfg.n_targets != 1 or cfg.learned_target or cfg.sensor != "bearing":
        raise ValueError(
            "compare-filters needs one scripted target and the bearing sensor, got "
            f"n_targets={cfg.n_targets}, learned_target={cfg.learned_target}, "
            f"sensor={cfg.sensor!r}"
        )
    env = MultiSeekEnv(config=cfg)
    ctl = make(controller, cfg, seed=seed)
    policies = dict.fromkeys(env.seekers, ctl)
    result = Comparison(cfg, controller, seed, runs={name: [] for name in FILTERS})
    deviation = 0.0
    for k in tqdm(range(episodes), desc="compare-filters", unit="ep", disable=not progress):
        episode = rollout(env, policies, seed=seed + k, record=True)
        belief_seed = int(env.simulator.belief_seeds[0])
        seekers = np.array(episode.seekers[1:])
        truth = np.array(episode.targets[1:])[:, 0]
        z = np.array(episode.measurements)[:, :, 0]
        env_est = np.array(episode.estimates[1:])[:, 0]
        for name in FILTERS:
            run, est = run_filter(name, cfg, seekers, z, truth, belief_seed)
            result.runs[name].append(run)
            if name == "particle":
                deviation = max(deviation, float(np.abs(est - env_est).max()))
    result.particle_deviation_m = deviation
    env.close()
    return result


def plot_errors(result: Comparison, path: str | Path) -> None:
    """PNG of the error over time: median and inter-quartile band over episodes, per filter."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    colours = {
        "particle": "tab:blue",
        "regularised": "tab:olive",
        "bootstrap": "tab:cyan",
        "particle_50k": "tab:purple",
        "ekf": "tab:orange",
        "ukf": "tab:green",
    }
    for name in result.runs:
        err = result.errors(name)
        steps = np.arange(1, err.shape[1] + 1)
        q25, q50, q75 = np.percentile(err, [25, 50, 75], axis=0)
        colour = colours.get(name)
        ax.fill_between(steps, q25, q75, color=colour, alpha=0.25, linewidth=0)
        ax.plot(steps, q50, color=colour, label=f"{name} (median, IQR band)")
    ax.axvline(result.config.settle_steps + 0.5, color="grey", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("position error (m)")
    n = len(next(iter(result.runs.values())))
    ax.set_title(
        f"{result.controller} controller, {'+'.join(result.config.episode_motions())} target, "
        f"{n} episodes"
    )
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(str(path), format="png")
