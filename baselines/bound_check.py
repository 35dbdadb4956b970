"""Controllers against a tracking bound that holds by construction (``multiseek bound-check``).

The scenario (``BOUND_CHECK_CONFIG``): a ``regular_prior`` target (``multiseek.world.dynamics``)
drawn from ``Beta(a, a)`` on the inner box ``[60, 140]^2`` m and on the velocity box
``[-0.4, 0.4]`` m/s per axis, moving by the filter's own linear model with ``position_noise =
0.5`` m and ``velocity_noise = 0.02`` m/s per step; the particle filter under test uses that
model (its prior is the uniform one of SPEC 3, wider than the truth's: not Bayes-optimal, which
only raises its error). Episode ``k`` uses seed ``seed + k`` for every controller.

Per controller (``multiseek.bounds.bound_check``): ``rms_error`` (settled mean of the per-step
RMS position error over episodes), ``bound_rms`` (settled mean of ``sqrt(trace J_k^-1)``, the
Bayesian bound of one recursion on the readings' information averaged over the closed-loop
episodes), ``efficiency = rms_error / bound_rms`` and its bootstrap ``efficiency_ci95``;
``oracle_rms``: the same RMS of a 20,000-particle filter that knows the true prior and motion
(``multiseek.bounds.oracle_errors``), on the same readings; ``wall_contacts``: episodes whose
target was reflected at a wall (there the truth leaves the model; expected 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from baselines.evaluate import build_controller, check_controllers
from multiseek.bounds import (
    bound_check,
    episode_information,
    oracle_errors,
    regular_prior_information,
    settled_mean,
    wall_contacts,
)
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout

#: the scenario on which the Bayesian bound holds (see the module docstring)
BOUND_CHECK_CONFIG = ScenarioConfig(
    target_motion="regular_prior",
    regular_prior_shape=4.0,
    patrol_margin=60.0,
    prior_velocity=0.4,
    position_noise=0.5,
    velocity_noise=0.02,
)
DEFAULT_CONTROLLERS = ("hover", "random", "circle")
ORACLE_PARTICLES = 20_000


@dataclass
class ControllerRuns:
    """The recorded episodes of one controller: seekers ``(E, K, S, 3)``, readings ``(E, K,
    S)`` (radians), true targets ``(E, K + 1, 4)`` (with step 0) and the env filter's errors
    ``(E, K)`` (metres), steps ``1..K``."""

    seekers: NDArray[np.float64]
    readings: NDArray[np.float64]
    targets: NDArray[np.float64]
    errors: NDArray[np.float64]


@dataclass
class BoundCheckResult:
    """Every controller's figures on the bound-check scenario."""

    config: ScenarioConfig
    episodes: int
    seed: int
    results: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """``{"episodes", "seed", "config", "prior_information", "results": {name: {...}}}``."""
        return {
            "episodes": self.episodes,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "prior_information": np.diag(regular_prior_information(self.config)).tolist(),
            "results": self.results,
        }


def record_runs(
    name: str, config: ScenarioConfig, seeds: Sequence[int], progress: Any = None
) -> ControllerRuns:
    """Play controller ``name`` for episodes ``seeds`` on ``config`` (one target) and record."""
    env = MultiSeekEnv(config=config)
    controller = build_controller(name, config)
    policies = dict.fromkeys(env.seekers, controller)
    seekers, readings, targets, errors = [], [], [], []
    for seed in seeds:
        ep = rollout(env, policies, seed=seed, record=True)
        truth = np.stack(ep.targets)[:, 0]  # (K + 1, 4)
        estimates = np.stack(ep.estimates)[1:, 0]
        seekers.append(np.stack(ep.seekers[1:]))
        readings.append(np.stack(ep.measurements)[:, :, 0])
        targets.append(truth)
        errors.append(np.hypot(*(truth[1:, :2] - estimates[:, :2]).T))
        if progress is not None:
            progress.update(1)
    env.close()
    return ControllerRuns(
        np.array(seekers), np.array(readings), np.array(targets), np.array(errors)
    )


def run_bound_check(
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    episodes: int = 100,
    seed: int = 0,
    config: ScenarioConfig = BOUND_CHECK_CONFIG,
    oracle_particles: int | None = ORACLE_PARTICLES,
    resamples: int = 1000,
    progress: bool = True,
) -> BoundCheckResult:
    """Every controller on episodes ``seed .. seed + episodes - 1`` of ``config`` (a
    ``regular_prior`` scenario, one target), its errors against the Bayesian bound and, unless
    ``oracle_particles`` is None, the oracle filter's on the same readings."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 2:
        raise ValueError(f"episodes must be an integer of at least 2, got {episodes!r}")
    if config.n_targets != 1:
        raise ValueError(f"bound-check needs n_targets=1, got {config.n_targets}")
    check_controllers(controllers, config)  # as compare checks them
    regular_prior_information(config)  # a regular_prior config, checked before any episode
    seeds = list(range(seed, seed + episodes))
    result = BoundCheckResult(config, episodes, seed)
    bar = tqdm(total=episodes * len(controllers), desc="bound-check", disable=not progress)
    for name in controllers:
        runs = record_runs(name, config, seeds, bar)
        info = episode_information(runs.seekers, runs.targets[:, 1:], config)
        check = bound_check(runs.errors, info, config, resamples=resamples, seed=seed)
        row: dict[str, Any] = {
            "rms_error": check.rms_error,
            "bound_rms": check.bound_rms,
            "efficiency": check.efficiency,
            "efficiency_ci95": list(check.efficiency_ci95),
            "wall_contacts": int(wall_contacts(runs.targets, config).sum()),
            "per_step_rms": check.per_step_rms.tolist(),
            "per_step_bound": check.per_step_bound.tolist(),
        }
        if oracle_particles is not None:
            oracle = oracle_errors(
                runs.seekers,
                runs.readings,
                runs.targets[:, 1:],
                config,
                particles=oracle_particles,
                seed=seed,
            )
            oracle_rms = float(settled_mean(np.sqrt((oracle**2).mean(axis=0)), config.settle_steps))
            row["oracle_rms"] = oracle_rms
            row["oracle_efficiency"] = oracle_rms / check.bound_rms
        result.results[name] = row
    bar.close()
    return result


TABLE_COLUMNS = (
    ("rms_error", "RMS error (m)"),
    ("bound_rms", "bound (m)"),
    ("efficiency", "efficiency"),
    ("efficiency_ci95", "efficiency 95 % CI"),
    ("oracle_rms", "oracle RMS (m)"),
    ("wall_contacts", "wall contacts"),
)


def table_rows(result: BoundCheckResult) -> tuple[list[str], list[list[Any]]]:
    """The columns and rows of the bound-check table."""
    columns = ["controller", *(label for _, label in TABLE_COLUMNS)]
    rows = []
    for name, row in result.results.items():
        cells: list[Any] = []
        for key, _ in TABLE_COLUMNS:
            value = row.get(key)
            if key == "efficiency_ci95" and value is not None:
                value = f"[{value[0]:.2f}, {value[1]:.2f}]"
            cells.append(value)
        rows.append([name, *cells])
    return columns, rows
