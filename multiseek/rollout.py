"""The one episode runner: policies through whole episodes of the PettingZoo env (every tool
that plays episodes, in ``baselines`` and ``integrations``, shares it)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from multiseek.env import MultiSeekEnv
from multiseek.wrappers import Policy


@dataclass
class Episode:
    """What one episode produced: the metrics of SPEC 4, the per-decision times (ms) and,
    when recorded, the per-step true and believed states."""

    metrics: dict[str, Any]
    decision_ms: list[float] = field(default_factory=list)
    seekers: list[np.ndarray] = field(default_factory=list)  # each (S, 3)
    targets: list[np.ndarray] = field(default_factory=list)  # each (T, 4)
    estimates: list[np.ndarray] = field(default_factory=list)  # each (T, 4)
    measurements: list[np.ndarray] = field(default_factory=list)  # each (S, T)


def step_ms_per_seeker(calls: Sequence[float], n_seekers: int) -> list[float]:
    """Each step's decision time per seeker (ms) from the per-call times ``calls`` of
    ``n_seekers`` seekers, in the order ``rollout`` made them: the sum of the step's calls over
    ``n_seekers``. A team planner solves for the team at the step's first call and serves the
    others from it, so a median over the calls would be a median of cache hits."""
    times = np.asarray(calls, dtype=np.float64)
    if n_seekers < 1 or times.size % n_seekers:
        raise ValueError(f"n_seekers {n_seekers} does not divide the {times.size} seeker calls")
    if n_seekers == 1:
        return cast("list[float]", times.tolist())
    return cast("list[float]", (times.reshape(-1, n_seekers).sum(axis=1) / n_seekers).tolist())


def rollout(
    env: MultiSeekEnv,
    policies: Mapping[str, Policy],
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    record: bool = False,
    on_step: Callable[[MultiSeekEnv], None] | None = None,
) -> Episode:
    """Play one episode from ``reset(seed)``; ``policies`` maps every agent to a policy
    ``(observation, view) -> action``. Controllers with ``reset(seed)`` are re-seeded."""
    missing = [a for a in env.possible_agents if a not in policies]
    if missing:
        raise ValueError(f"no policy for agents {missing}")
    for p in {id(p): p for p in policies.values()}.values():
        reset = getattr(p, "reset", None)
        if callable(reset):
            reset(seed)
    obs, _ = env.reset(seed=seed, options=options)
    episode = Episode(metrics={})
    sim = env.simulator

    def snapshot() -> None:
        if record:
            episode.seekers.append(sim.state.seekers[0].copy())
            episode.targets.append(sim.state.targets[0].copy())
            episode.estimates.append(sim.belief.estimate()[0].copy())

    snapshot()
    if on_step is not None:
        on_step(env)
    while env.agents:
        actions = {}
        for agent in env.agents:
            view = env.belief_view(agent)
            t0 = time.perf_counter()
            actions[agent] = policies[agent](obs[agent], view)
            if agent in env.seekers:
                episode.decision_ms.append(1e3 * (time.perf_counter() - t0))
        obs, _, _, _, _ = env.step(actions)
        snapshot()
        if record:
            episode.measurements.append(sim.measurements[0].copy())
        if on_step is not None:
            on_step(env)
    episode.metrics = env.episode_metrics()
    return episode
