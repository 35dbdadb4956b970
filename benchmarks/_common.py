"""Helpers shared by the benchmark scripts (run them with ``PYTHONPATH=$PWD``)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from multiseek.env import MultiSeekEnv
from multiseek.metrics import Z_95, mean_interval
from multiseek.rollout import Episode, rollout
from multiseek.rollout import step_ms_per_seeker as rollout_step_ms

#: an episode whose settled error is over this (m) is lost (the team table's rule)
LOST_M = 10.0


def seed_range(text: str) -> range:
    """``--seeds FIRST-LAST`` (inclusive, non-negative) as a range, for argparse's ``type``:
    anything else is argparse's one-line error naming the value."""
    first, sep, last = text.partition("-")
    if not (sep and first.isdigit() and last.isdigit()) or int(last) < int(first):
        raise argparse.ArgumentTypeError(
            f"expected FIRST-LAST with 0 <= FIRST <= LAST (e.g. 10000-10099), got {text!r}"
        )
    return range(int(first), int(last) + 1)


def seed_list(text: str) -> list[int]:
    """``--seeds`` as ``FIRST-LAST`` (``seed_range``) or a comma list of distinct non-negative
    seeds (``1,5,7``), for argparse's ``type``."""
    if "-" in text:
        return list(seed_range(text))
    parts = [p.strip() for p in text.split(",")]
    if not parts or not all(p.isdigit() for p in parts) or len(set(parts)) != len(parts):
        raise argparse.ArgumentTypeError(
            f"expected FIRST-LAST or a comma list of distinct non-negative seeds, got {text!r}"
        )
    return [int(p) for p in parts]


def step_ms_per_seeker(episode: Episode, n_seekers: int) -> list[float]:
    """``multiseek.rollout.step_ms_per_seeker`` of ``episode``'s seeker calls."""
    return rollout_step_ms(episode.decision_ms, n_seekers)


def play(
    env: MultiSeekEnv, policies: Mapping[str, Any], seeds: Sequence[int]
) -> list[dict[str, float]]:
    """One episode of ``env`` per seed with ``policies`` (``multiseek.rollout``): the seed,
    the settled tracking error (m), the collision rate and the separation violations (both
    fractions of the steps)."""
    out = []
    for seed in seeds:
        metrics = rollout(env, policies, seed=seed).metrics
        out.append(
            {
                "seed": seed,
                "settled_m": float(metrics["tracking_error_settled"]),
                "collision_rate": float(metrics["collision_rate"]),
                "separation_rate": float(metrics["seeker_separation_violations"]),
            }
        )
    return out


def safety_row(episodes: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """The figures of ``play``'s episodes: the settled error's mean and the half-width of its
    95 % interval (m, ``multiseek.metrics.mean_interval``), the collision steps and the worst
    episode's collision share (%)."""
    settled = mean_interval([e["settled_m"] for e in episodes])
    collisions = np.array([e["collision_rate"] for e in episodes])
    return {
        "settled_m": _defined(settled.mean),
        "settled_ci95": Z_95 * _defined(settled.se),
        "collision_pct": 100 * float(collisions.mean()),
        "worst_episode_collision_pct": 100 * float(collisions.max()),
    }


def mean_ci95(values: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """The mean of ``values`` and the half-width of its 95 % interval
    (``multiseek.metrics.mean_interval``)."""
    interval = mean_interval(np.asarray(values))
    return _defined(interval.mean), Z_95 * _defined(interval.se)


def paired_difference(values: Sequence[float], reference: Sequence[float]) -> tuple[float, float]:
    """The mean of ``values - reference`` over the same episodes and the half-width of its
    95 % interval."""
    return mean_ci95(np.asarray(values) - np.asarray(reference))


def welch_interval(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Difference of means ``a - b`` with Welch's 95 % interval ``(diff, low, high)`` (for
    samples that are not paired: training seeds, or two sets of episodes)."""
    from scipy import stats

    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1)) if se > 0 else 1.0
    half = float(stats.t.ppf(0.975, df)) * se
    diff = float(a.mean() - b.mean())
    return diff, diff - half, diff + half


def _defined(value: float | None) -> float:
    """``mean_interval``'s figure, NaN where it is undefined (no episode; one, for the
    standard error)."""
    return math.nan if value is None else float(value)


def safety_table(
    lead: Sequence[str],
    tail: Sequence[str],
    rows: Sequence[tuple[Sequence[str], Mapping[str, float], Sequence[str]]],
    digits: int,
) -> str:
    """A markdown table of ``safety_row`` figures: per row its ``lead`` cells, then ``settled
    ± ci | collision % | worst %`` (``digits`` decimals for the metres), then its ``tail``
    cells; ``lead`` and ``tail`` name those columns."""
    header = [*lead, "settled m (95 % CI)", "collision %", "worst ep. coll. %", *tail]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for first, row, last in rows:
        safety = (
            f"{row['settled_m']:.{digits}f} ± {row['settled_ci95']:.{digits}f}",
            f"{row['collision_pct']:.2f}",
            f"{row['worst_episode_collision_pct']:.1f}",
        )
        lines.append("| " + " | ".join([*first, *safety, *last]) + " |")
    return "\n".join(lines)


def difference_cell(row: Mapping[str, float], key: str, digits: int) -> str:
    """``+mean ± ci`` of the paired difference ``row[key]`` and its ``row["diff_ci95"]``;
    empty where the row has none."""
    if key not in row:
        return ""
    return f"{row[key]:+.{digits}f} ± {row['diff_ci95']:.{digits}f}"
