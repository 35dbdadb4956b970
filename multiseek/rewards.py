"""Rewards (SPEC 4): ``r_i = -(mean_j H_j + lambda * sum_j C_ij)`` for seeker ``i``;
a learned target ``j`` earns ``+H_j`` (or its tracking error, ``target_reward``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats, mean_last, sum_last
from multiseek.config import ScenarioConfig


def seeker_rewards(
    entropy: Floats, collision: Floats, config: ScenarioConfig
) -> NDArray[np.float64]:
    """Per-seeker rewards ``(B, S)`` from entropies ``(B, T)`` (nats) and collision penalties
    ``(B, S, T)`` (belief mass within ``safe_distance``)."""
    return seeker_rewards_of(mean_last(entropy), sum_last(collision), config)


def seeker_rewards_of(
    mean_entropy: Floats, collision_mass: Floats, config: ScenarioConfig
) -> NDArray[np.float64]:
    """``seeker_rewards`` from its two terms: the mean entropy over targets ``(B,)`` (nats)
    and each seeker's collision penalty summed over targets ``(B, S)``."""
    return -(mean_entropy[:, None] + config.collision_weight * collision_mass)


def target_rewards(
    entropy: Floats, tracking_error: Floats, config: ScenarioConfig
) -> NDArray[np.float64]:
    """Per-target rewards ``(B, T)``: the entropy of the seekers' belief of it (zero-sum with
    their information term), or its tracking error in units of ``safe_distance``."""
    if config.target_reward == "tracking_error":
        return np.asarray(tracking_error / config.safe_distance, dtype=np.float64)
    return np.asarray(entropy, dtype=np.float64)
