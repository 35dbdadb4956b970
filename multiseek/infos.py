"""``infos`` of the agents (SPEC 5), built from the batched Simulator for one environment:
the state after the step's motion (radians, metres, nats).

Every info has the same keys, shapes and dtypes at reset and at every step (numbers and
arrays only), so that libraries that build their specs from ``reset`` (TorchRL's
``PettingZooWrapper``) can drive the env: ``measurement`` is NaN at reset, and the SPEC 4
metrics appear as ``episode_<metric>`` floats, NaN until the episode's last step
(``episode_time_to_localize`` stays NaN where the episode never localised;
``episode_seeker_separation_violations`` is 0.0 with one seeker).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.metrics import METRIC_NAMES
from multiseek.sim import Simulator

AgentID = str

#: the ``infos`` keys of the SPEC 4 metrics, ``episode_<metric>`` (every name of
#: ``METRIC_NAMES``, ``seeker_separation_violations`` included)
EPISODE_KEYS = tuple(f"episode_{name}" for name in METRIC_NAMES)
_NO_EPISODE = dict.fromkeys(EPISODE_KEYS, math.nan)


def episode_fields(metrics: dict[str, Any] | None) -> dict[str, float]:
    """The ``episode_<metric>`` floats of a SPEC 4 metrics dict (all NaN for None; a metric
    that is None, ``time_to_localize`` of an episode that never localised, becomes NaN)."""
    if metrics is None:
        return dict(_NO_EPISODE)
    return {
        f"episode_{name}": math.nan if metrics[name] is None else float(metrics[name])
        for name in METRIC_NAMES
    }


def single_agent_info(info: dict[str, Any]) -> dict[str, Any]:
    """An agent's info as the Gymnasium faces (``SeekerEnv``, the vector envs) give it: the
    ``episode_*`` keys only once the episode has ended, as Gymnasium's convention for episode
    statistics has it (its env checker compares step infos with ``==``, which NaN never
    passes). ``episode_tracking_error`` is finite exactly when the episode has ended."""
    if math.isnan(info[EPISODE_KEYS[0]]):
        return {k: v for k, v in info.items() if k not in _NO_EPISODE}
    return info


def agent_infos(
    sim: Simulator, env: int, seekers: list[AgentID], targets: list[AgentID], first: bool
) -> dict[AgentID, dict[str, Any]]:
    """``infos`` of environment ``env`` of ``sim`` for the named agents (SPEC 5): the state
    after the step's motion; ``first`` at reset (no measurement, no filter reset yet). The
    ``episode_*`` keys hold the episode's metrics once it reached ``max_steps``."""
    est = sim.belief.estimate()[env]
    entropy = sim.entropy[env]
    error = sim.tracking_error[env]
    dist = sim.true_distance[env]
    reset = sim.belief.reset_flags[env]
    ended = not first and int(sim.state.step[env]) >= sim.config.max_steps
    episode = episode_fields(sim.episode_metrics(env) if ended else None)
    infos: dict[AgentID, dict[str, Any]] = {}
    # the simulator's per-env summaries (its rewards' terms), as Python floats
    mean_entropy = float(sim.mean_entropy[env])  # == entropy.mean()
    mean_error = float(sim.mean_error[env])
    collision = sim.collision_mass[env].tolist()
    any_reset = bool(np.count_nonzero(reset)) and not first  # reset.any(), without its wrapper
    # NaN after a reset (Simulator.reset clears the readings), the step's readings after it
    measurements = sim.measurements[env]
    for i, a in enumerate(seekers):
        infos[a] = {
            "measurement": measurements[i].copy(),
            "entropy": mean_entropy,
            "collision_penalty": collision[i],
            "tracking_error": mean_error,
            "estimate": est.copy(),
            "true_distance": dist[i].copy(),
            "filter_reset": any_reset,
            **episode,
        }
    if targets:
        entropies, errors, resets = entropy.tolist(), error.tolist(), reset.tolist()
        for j, a in enumerate(targets):
            infos[a] = {
                "entropy": entropies[j],
                "tracking_error": errors[j],
                "estimate": est[j].copy(),
                "true_distance": dist[:, j].copy(),
                "filter_reset": resets[j] and not first,
                **episode,
            }
    return infos


def batched_infos(
    sim: Simulator,
) -> tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]:
    """The per-agent numbers of ``agent_infos`` for every environment at once, as float arrays:
    the seekers' ``(B, S)`` (``measurement`` ``(B, S, T)``, radians, NaN after a reset) and the
    targets' ``(B, T)``. ``filter_reset`` is 1.0 where the filter restarted on the last step;
    the ``episode_*`` metrics are NaN except in environments at ``max_steps``."""
    b, s = sim.seeker_reward.shape
    t = sim.entropy.shape[1]
    entropy, error = sim.entropy, sim.tracking_error  # (B, T)
    reset = sim.belief.reset_flags.astype(np.float64)  # (B, T)
    episode = np.full((len(EPISODE_KEYS), b), math.nan)
    for env in np.nonzero(sim.state.step >= sim.config.max_steps)[0].tolist():
        episode[:, env] = list(episode_fields(sim.episode_metrics(env)).values())
    per_env = (b, s)
    seekers: dict[str, NDArray[np.float64]] = {
        "measurement": sim.measurements,
        "entropy": np.broadcast_to(sim.mean_entropy[:, None], per_env),
        "collision_penalty": sim.collision_mass,
        "tracking_error": np.broadcast_to(sim.mean_error[:, None], per_env),
        "filter_reset": np.broadcast_to(reset.max(axis=1)[:, None], per_env),
    }
    targets: dict[str, NDArray[np.float64]] = {
        "entropy": entropy,
        "tracking_error": error,
        "filter_reset": reset,
    }
    for key, values in zip(EPISODE_KEYS, episode, strict=True):
        seekers[key] = np.broadcast_to(values[:, None], per_env)
        targets[key] = np.broadcast_to(values[:, None], (b, t))
    return seekers, targets
