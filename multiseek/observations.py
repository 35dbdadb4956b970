"""Observations and their spaces (SPEC 5), built batch-first from a Simulator.

Seeker observations ``(B, S, dim)`` (or ``(B, S, C, bins, bins)`` for ``grid``) and target
observations ``(B, T, dim)``. Positions in metres (``paper``) or normalised by the area size
(``rich``, target); headings radians east of north.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, TypeVar, cast

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator

if TYPE_CHECKING:
    _Scalar = TypeVar("_Scalar", bound=np.generic)

TWO_PI = 2 * math.pi
RICH_OWN = 6  # sin h, cos h, distance to the four walls
RICH_PER_TARGET = 9
RICH_PER_OTHER = 2
TARGET_OWN = 4
TARGET_PER_SEEKER = 4
TARGET_BELIEF = 5


def seeker_observation_space(config: ScenarioConfig) -> spaces.Box:
    """The ``Box`` of one seeker's observation in ``config.obs_mode``."""
    s, t, a, v = config.n_seekers, config.n_targets, config.area_size, config.prior_velocity
    if config.obs_mode == "paper":
        low = [0.0, 0.0, 0.0] + [0.0, 0.0, -v, -v] * t + [0.0, 0.0] * (s - 1)
        high = [a, a, TWO_PI] + [a, a, v, v] * t + [a, a] * (s - 1)
        return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
    if config.obs_mode == "rich":
        dim = RICH_OWN + RICH_PER_TARGET * t + RICH_PER_OTHER * (s - 1)
        return spaces.Box(-1.0, 1.0, (dim,), dtype=np.float32)
    bins = config.entropy_bins
    return spaces.Box(0.0, 1.0, (t + 1, bins, bins), dtype=np.float32)


_BOUNDS: dict[int, tuple[ScenarioConfig, NDArray[np.float32], NDArray[np.float32]]] = {}


def _paper_bounds(config: ScenarioConfig) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The ``paper`` observation's bounds (float32), cached per config object (hashing the
    frozen config on every step costs more than building the observation)."""
    entry = _BOUNDS.get(id(config))
    if entry is None or entry[0] is not config:
        space = seeker_observation_space(config)
        if len(_BOUNDS) > 64:
            _BOUNDS.clear()
        low = np.asarray(space.low, dtype=np.float32)
        high = np.asarray(space.high, dtype=np.float32)
        entry = (config, low, high)
        _BOUNDS[id(config)] = entry
    return entry[1], entry[2]


def target_observation_space(config: ScenarioConfig) -> spaces.Box:
    """The ``Box`` of one learned target's observation."""
    dim = TARGET_OWN + TARGET_PER_SEEKER * config.n_seekers + TARGET_BELIEF
    return spaces.Box(-1.0, 1.0, (dim,), dtype=np.float32)


def _others(x: NDArray[_Scalar], s: int) -> NDArray[_Scalar]:
    """For each seeker ``i``, the rows of the other seekers: ``(B, S, S - 1, ...)``."""
    if s == 1:
        return x[:, :0][:, None].repeat(1, axis=1)
    idx = np.array([[k for k in range(s) if k != i] for i in range(s)])
    return x[:, idx]


def seeker_observations(sim: Simulator) -> NDArray[np.float32]:
    """Every seeker's observation: ``(B, S, dim)`` or ``(B, S, T + 1, bins, bins)``."""
    c = sim.config
    if c.obs_mode == "grid":
        return seeker_grid_observations(c, sim.state.seekers, sim.belief.image())
    return build_seeker_observations(
        c,
        sim.state.seekers,
        sim.belief.estimate(),
        sim.belief.spread() if c.obs_mode == "rich" else None,
        sim.entropy,
        sim.collision,
    )


def build_seeker_observations(
    config: ScenarioConfig,
    seekers: Floats,
    estimate: Floats,
    spread: Floats | None,
    entropy: Floats,
    collision: Floats,
) -> NDArray[np.float32]:
    """``paper`` or ``rich`` observations ``(B, S, dim)`` from seekers ``(B, S, 3)``, the
    estimate ``(B, T, 4)``, the position spread ``(B, T, 2)`` (metres, ``rich`` only), the
    entropy ``(B, T)`` (nats) and the collision penalty ``(B, S, T)``."""
    c = config
    b, s = seekers.shape[:2]
    est = estimate
    t = est.shape[1]
    if c.obs_mode == "paper":
        # clipping after the float32 cast equals clipping before it: the bounds are float32
        low, high = _paper_bounds(c)
        out = np.empty((b, s, low.shape[0]), dtype=np.float32)
        out[..., :3] = seekers
        out[..., 3 : 3 + 4 * t] = est.reshape(b, 1, 4 * t)
        if s > 1:
            out[..., 3 + 4 * t :] = _others(seekers[..., :2], s).reshape(b, s, -1)
        np.minimum(out, high, out=out)
        np.maximum(out, low, out=out)
        return out
    if c.obs_mode != "rich" or spread is None:
        raise ValueError(f"build_seeker_observations builds paper or rich, got {c.obs_mode!r}")
    a = c.area_size
    pos = seekers[..., :2]
    h = seekers[..., 2]
    own = np.stack(
        [
            np.sin(h),
            np.cos(h),
            pos[..., 0] / a,
            1 - pos[..., 0] / a,
            pos[..., 1] / a,
            1 - pos[..., 1] / a,
        ],
        axis=-1,
    )
    rel = (est[:, None, :, :2] - pos[:, :, None, :]) / a  # (B, S, T, 2)
    dist = np.linalg.norm(rel, axis=-1, keepdims=True) / math.sqrt(2)
    vel = np.broadcast_to(est[:, None, :, 2:] / c.prior_velocity, rel.shape)
    spread_n = np.broadcast_to(spread[:, None] / (a / 2), rel.shape)
    ent = np.broadcast_to((entropy / math.log(c.entropy_bins**2))[:, None, :, None], dist.shape)
    target_block = np.concatenate([rel, dist, vel, spread_n, ent, collision[..., None]], axis=-1)
    others = (_others(pos, s) - pos[:, :, None, :]) / a
    out = np.concatenate([own, target_block.reshape(b, s, -1), others.reshape(b, s, -1)], axis=-1)
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def seeker_grid_observations(
    config: ScenarioConfig, seekers: Floats, image: NDArray[np.float32]
) -> NDArray[np.float32]:
    """``grid`` observations ``(B, S, T + 1, bins, bins)``: the belief images ``(B, T, bins,
    bins)`` and a channel marking the asking seeker (1.0) and the others (0.5)."""
    b, s = seekers.shape[:2]
    t, bins = image.shape[1], image.shape[-1]
    out = np.zeros((b, s, t + 1, bins, bins), dtype=np.float32)
    out[:, :, :t] = image[:, None]
    cells = np.clip((seekers[..., :2] * (bins / config.area_size)).astype(np.int64), 0, bins - 1)
    rows = np.arange(b)
    for i in range(s):
        for k in range(s):
            value = 1.0 if i == k else 0.5
            cell = out[rows, i, t, cells[:, k, 0], cells[:, k, 1]]
            out[rows, i, t, cells[:, k, 0], cells[:, k, 1]] = np.maximum(cell, value)
    return out


def target_observations(sim: Simulator) -> NDArray[np.float32]:
    """Every target's observation ``(B, T, dim)``: own state, the seekers, and the seekers'
    belief of it (mean and spread relative to itself, and its entropy), all normalised."""
    c = sim.config
    a = c.area_size
    targets = sim.state.targets
    seekers = sim.state.seekers
    b, t = targets.shape[:2]
    s = seekers.shape[1]
    speed = c.target_speed if c.target_speed > 0 else 1.0
    own = np.concatenate([targets[..., :2] / a, targets[..., 2:] / speed], axis=-1)
    rel = (seekers[:, None, :, :2] - targets[:, :, None, :2]) / a  # (B, T, S, 2)
    h = np.broadcast_to(seekers[:, None, :, 2], (b, t, s))
    seek = np.concatenate([rel, np.sin(h)[..., None], np.cos(h)[..., None]], axis=-1)
    est = sim.belief.estimate()
    belief = np.concatenate(
        [
            (est[..., :2] - targets[..., :2]) / a,
            sim.belief.spread() / (a / 2),
            (sim.entropy / math.log(c.entropy_bins**2))[..., None],
        ],
        axis=-1,
    )
    out = np.concatenate([own, seek.reshape(b, t, -1), belief], axis=-1)
    return cast("NDArray[np.float32]", np.clip(out, -1.0, 1.0).astype(np.float32))
