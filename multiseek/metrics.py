"""Per-episode metrics (SPEC 4), accumulated step by step for a batch of environments.

``tracking_error``: mean over steps of the distance (metres) between the true and estimated
target positions (averaged over targets); ``tracking_error_settled``: the same over steps
``settle_steps + 1 .. max_steps`` (the last step's error alone when an episode has no more
than ``settle_steps`` steps); ``collision_rate``: fraction of steps on which some seeker
is within ``safe_distance`` of a true target; ``average_cost``: mean seeker reward;
``time_to_localize``: first step after which the error stays under ``localize_threshold``;
``paper_settled_error``: the paper's Table 2 figure, the error summed over steps
``settle_steps + 1 .. max_steps`` and divided by the number of steps ``K`` (100), metres:
``(K - settle_steps) / K`` (0.75) times ``tracking_error_settled`` (an episode of no more
than ``settle_steps`` steps: its last step's error over ``K``, the settled window being that
step alone).
``seeker_separation_violations``: fraction of steps on which two seekers are under
``SEPARATION_DISTANCE`` (5 m) apart (0.0 with one seeker: no pair can be too close).

``summarize_episode`` turns one episode's per-step records into these metrics;
``summarize_episodes`` turns the metric dicts of many episodes into means, standard errors and
95 % confidence intervals (every evaluation in ``baselines`` and ``benchmarks`` reports those).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import ScenarioConfig

METRIC_NAMES = (
    "tracking_error",
    "tracking_error_settled",
    "collision_rate",
    "average_cost",
    "time_to_localize",
    # the paper's Table 2 figure (see summarize_episode)
    "paper_settled_error",
    "seeker_separation_violations",
)

#: seekers closer than this (metres) on a step count as a separation violation (SPEC 4)
SEPARATION_DISTANCE = 5.0


def seekers_too_close(seekers: Floats) -> NDArray[np.bool_]:
    """Whether some pair of seekers ``(B, S, 3)`` ``[n, e, h]`` is under
    ``SEPARATION_DISTANCE`` metres apart: ``(B,)`` (all False for one seeker)."""
    pos = np.asarray(seekers, dtype=np.float64)[..., :2]
    n_seekers = pos.shape[1]
    if n_seekers < 2:
        return np.zeros(pos.shape[0], dtype=bool)
    first, second = np.triu_indices(n_seekers, k=1)
    gap = pos[:, first] - pos[:, second]  # (B, pairs, 2)
    return np.asarray(
        np.any(np.hypot(gap[..., 0], gap[..., 1]) < SEPARATION_DISTANCE, axis=1), dtype=bool
    )


class EpisodeMetrics:
    """Per-step records ``(B, max_steps)`` and the episode summary of each environment."""

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        self.config = config
        shape = (batch_size, config.max_steps)
        self.error = np.zeros(shape)
        self.collided = np.zeros(shape, dtype=bool)
        self.reward = np.zeros(shape)
        self.too_close = np.zeros(shape, dtype=bool)
        self._rows = np.arange(batch_size)

    def reset(self, env_ids: Sequence[int] | None = None) -> None:
        ids = slice(None) if env_ids is None else list(env_ids)
        self.error[ids] = 0.0
        self.collided[ids] = False
        self.reward[ids] = 0.0
        self.too_close[ids] = False

    def record(
        self,
        step: NDArray[np.integer],
        error: Floats,
        collided: NDArray[np.bool_],
        reward: Floats,
        seekers: Floats | None = None,
    ) -> None:
        """Record step ``step (B,)`` (1-based) of each environment; ``seekers (B, S, 3)`` the
        seekers' poses after the step (None: no separation violation recorded)."""
        if len(step) == 1:  # one environment (the PettingZoo env): scalar stores
            self._record_one(int(step[0]) - 1, error[0], collided[0], reward[0], seekers)
            return
        col = np.asarray(step) - 1
        # one seeker (or none given): never too close, as reset() left too_close
        close = None if seekers is None or seekers.shape[1] < 2 else seekers_too_close(seekers)
        if col.max() < self.error.shape[1]:  # every environment within its max_steps
            rows: NDArray[np.intp] = self._rows
        else:  # steps past max_steps are not kept
            rows = np.nonzero(col < self.error.shape[1])[0]
            col = col[rows]
            error, reward = np.asarray(error)[rows], np.asarray(reward)[rows]
            collided = np.asarray(collided)[rows]
            close = None if close is None else close[rows]
        self.error[rows, col] = error
        self.collided[rows, col] = collided
        self.reward[rows, col] = reward
        if close is not None:
            self.too_close[rows, col] = close

    def _record_one(
        self, col: int, error: float, collided: bool, reward: float, seekers: Floats | None
    ) -> None:
        """``record`` of a batch of one: step ``col + 1``, kept when within ``max_steps``."""
        if col >= self.error.shape[1]:
            return
        self.error[0, col] = error
        self.collided[0, col] = collided
        self.reward[0, col] = reward
        if seekers is not None and seekers.shape[1] >= 2:
            self.too_close[0, col] = seekers_too_close(seekers)[0]

    def summary(self, env: int, steps: int | None = None) -> dict[str, Any]:
        """The metrics of environment ``env`` over its first ``steps`` steps."""
        steps = self.config.max_steps if steps is None else steps
        return summarize_episode(
            self.error[env, :steps],
            self.collided[env, :steps],
            self.reward[env, :steps],
            self.config.settle_steps,
            self.config.localize_threshold,
            self.too_close[env, :steps],
        )


def summarize_episode(
    error: Floats,
    collided: NDArray[np.bool_],
    reward: Floats,
    settle_steps: int,
    localize_threshold: float,
    too_close: NDArray[np.bool_] | None = None,
) -> dict[str, Any]:
    """SPEC 4 metrics of one episode from its per-step error, collision and reward;
    ``too_close`` whether two seekers were under 5 m apart on each step (None: never)."""
    steps = len(error)
    if steps == 0:
        raise ValueError("summarize_episode needs at least one step, got 0")
    settled = error[settle_steps:] if steps > settle_steps else error[-1:]
    above = np.nonzero(~(error < localize_threshold))[0]  # a NaN error is not localised
    if len(above) == 0:
        ttl: int | None = 1
    elif above[-1] + 1 < steps:
        ttl = int(above[-1]) + 2
    else:
        ttl = None
    return {
        "tracking_error": float(np.mean(error)),
        "tracking_error_settled": float(np.mean(settled)),
        "collision_rate": float(np.mean(collided)),
        "average_cost": float(np.mean(reward)),
        "time_to_localize": ttl,
        "paper_settled_error": float(np.sum(settled) / steps),
        "seeker_separation_violations": 0.0 if too_close is None else float(np.mean(too_close)),
    }


#: the normal quantile of a two-sided 95 % interval (the intervals are normal approximations)
Z_95 = 1.959963984540054


@dataclass(frozen=True)
class MetricSummary:
    """One metric over episodes: the mean of its ``n`` defined values (``time_to_localize``
    is undefined for an episode that never localised), the standard error of that mean
    (None for fewer than two values) and its normal-approximation 95 % interval."""

    mean: float | None
    se: float | None
    ci95: tuple[float, float] | None
    n: int


@dataclass(frozen=True)
class EpisodesSummary:
    """The metrics of ``episodes`` episodes: one ``MetricSummary`` per metric and the
    fraction of episodes that localised."""

    episodes: int
    metrics: dict[str, MetricSummary]
    localized_fraction: float

    def mean_row(self, intervals: bool = False) -> dict[str, Any]:
        """``{"episodes", <metric>: mean, ..., "localized": fraction}`` (the JSON rows of the
        learned-seeker and evasive-target evaluations); with ``intervals`` also
        ``<metric>_ci95``: ``[low, high]`` or None."""
        out: dict[str, Any] = {"episodes": self.episodes}
        out.update({name: m.mean for name, m in self.metrics.items()})
        if intervals:
            out.update(
                {
                    f"{name}_ci95": None if m.ci95 is None else list(m.ci95)
                    for name, m in self.metrics.items()
                }
            )
        out["localized"] = self.localized_fraction
        return out


def mean_interval(values: Sequence[float] | Floats) -> MetricSummary:
    """The mean of ``values`` (per-episode figures, or per-episode paired differences), its
    standard error and normal-approximation 95 % interval ``mean +- 1.96 se`` (None for fewer
    than two values; everything None for none)."""
    array = np.asarray(values, dtype=np.float64)
    if len(array) == 0:
        return MetricSummary(None, None, None, 0)
    mean = float(array.mean())
    se = float(array.std(ddof=1) / math.sqrt(len(array))) if len(array) > 1 else None
    ci = None if se is None else (mean - Z_95 * se, mean + Z_95 * se)
    return MetricSummary(mean, se, ci, len(array))


def summarize_episodes(
    rows: Sequence[Mapping[str, Any]], names: Sequence[str] = METRIC_NAMES
) -> EpisodesSummary:
    """Means, standard errors and 95 % intervals of the metrics ``names`` over episodes
    ``rows`` (each a dict of SPEC 4 metrics, e.g. ``Episode.metrics``); None values (an
    episode that never localised) are left out of their metric."""
    if not rows:
        raise ValueError("summarize_episodes needs at least one episode, got 0")
    metrics = {
        name: mean_interval([r[name] for r in rows if r.get(name) is not None]) for name in names
    }
    localized = sum(r.get("time_to_localize") is not None for r in rows)
    return EpisodesSummary(len(rows), metrics, localized / len(rows))
