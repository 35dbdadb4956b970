"""Helpers shared by the benchmark scripts (run them with ``PYTHONPATH=$PWD``)."""

from __future__ import annotations

import numpy as np

from multiseek.rollout import Episode


def step_ms_per_seeker(episode: Episode, n_seekers: int) -> list[float]:
    """The decision time of each step of ``episode`` in milliseconds per seeker: the sum of the
    step's ``n_seekers`` seeker calls (``Episode.decision_ms``, in the order ``rollout`` made
    them) over ``n_seekers``. A joint planner solves for the team at the step's first call, so
    the sum is the team's decision time."""
    calls = np.asarray(episode.decision_ms, dtype=np.float64)
    if n_seekers < 1 or calls.size % n_seekers:
        raise ValueError(
            f"n_seekers {n_seekers} does not divide the episode's {calls.size} seeker calls"
        )
    return (calls.reshape(-1, n_seekers).sum(axis=1) / n_seekers).tolist()
