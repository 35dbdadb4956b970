"""``infos`` of the agents (SPEC 5), built from the batched Simulator for one environment:
the state after the step's motion (radians, metres, nats)."""

from __future__ import annotations

from typing import Any

import numpy as np

from multiseek.sim import Simulator

AgentID = str


def agent_infos(
    sim: Simulator, env: int, seekers: list[AgentID], targets: list[AgentID], first: bool
) -> dict[AgentID, dict[str, Any]]:
    """``infos`` of environment ``env`` of ``sim`` for the named agents (SPEC 5): the state
    after the step's motion; ``first`` at reset (no measurement, no filter reset yet)."""
    est = sim.belief.estimate()[env]
    entropy = sim.entropy[env]
    error = sim.tracking_error[env]
    dist = sim.true_distance[env]
    reset = sim.belief.reset_flags[env]
    infos: dict[AgentID, dict[str, Any]] = {}
    # the per-env summaries once, as Python floats (the same values as per-agent numpy calls)
    mean_entropy = float(np.add.reduce(entropy) / entropy.shape[0])  # == entropy.mean()
    mean_error = float(np.add.reduce(error) / error.shape[0])
    collision = np.add.reduce(sim.collision[env], axis=-1).tolist()
    any_reset = bool(reset.any()) and not first
    for i, a in enumerate(seekers):
        info: dict[str, Any] = {
            "entropy": mean_entropy,
            "collision_penalty": collision[i],
            "tracking_error": mean_error,
            "estimate": est.copy(),
            "true_distance": dist[i].copy(),
            "filter_reset": any_reset,
        }
        if not first:
            info["measurement"] = sim.measurements[env, i].copy()
        infos[a] = info
    if targets:
        entropies, errors, resets = entropy.tolist(), error.tolist(), reset.tolist()
        for j, a in enumerate(targets):
            infos[a] = {
                "entropy": entropies[j],
                "tracking_error": errors[j],
                "estimate": est[j].copy(),
                "true_distance": dist[:, j].copy(),
                "filter_reset": resets[j] and not first,
            }
    return infos
