"""Readings and checks shared by the tests of the standalone filters (EKF, UKF, particle)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from multiseek.world.sensors import BearingSensor, wrap_2pi

SIGMA = np.radians(5.0)
_GEOMETRY = BearingSensor(float(SIGMA))
#: two seekers ``[n, e, h]`` (metres, radians) seeing the centre of the area at right angles
RIGHT_ANGLE_POSES = np.array([[60.0, 100.0, 0.0], [100.0, 60.0, np.pi / 2]])
CENTRE = np.array([100.0, 100.0])


def bearings(
    rng: np.random.Generator, target: np.ndarray, poses: np.ndarray, sigma: float = SIGMA
) -> np.ndarray:
    """Noisy relative bearings ``(S,)`` of ``target [n, e]`` from ``poses (S, 3)``."""
    beta = _GEOMETRY.relative_bearing(poses, np.broadcast_to(target[:2], (len(poses), 2)))
    return wrap_2pi(beta + sigma * rng.standard_normal(len(poses)))


def is_spd(p: np.ndarray) -> bool:
    """True when ``p`` is finite, symmetric and positive definite."""
    if not np.all(np.isfinite(p)) or not np.allclose(p, p.T, rtol=0, atol=1e-9 * np.abs(p).max()):
        return False
    return bool(np.all(np.linalg.eigvalsh(p) > 0))


def localise(make_filter: Callable[[int], Any], seeds: range, steps: int = 10) -> np.ndarray:
    """Position errors ``(len(seeds),)`` metres of ``make_filter(seed)`` after ``steps`` steps
    of readings of a target at ``CENTRE`` from ``RIGHT_ANGLE_POSES`` (readings seeded ``1000 +
    seed``)."""
    errors = []
    for seed in seeds:
        rng = np.random.default_rng(1000 + seed)
        f = make_filter(seed)
        for _ in range(steps):
            f.predict(1.0)
            f.update(bearings(rng, CENTRE, RIGHT_ANGLE_POSES), RIGHT_ANGLE_POSES)
        errors.append(np.linalg.norm(f.estimate[:2] - CENTRE))
    return np.array(errors)


def env_trace(belief: str, seed: int = 7, steps: int = 15) -> list[np.ndarray]:
    """Per step of the default env on ``belief`` (reset with ``seed``, ``seeker_0`` turning
    through its actions): the estimates of ``seeker_0``'s info and its reward, concatenated."""
    import multiseek

    env = multiseek.parallel_env(belief=belief)
    env.reset(seed=seed)
    out = []
    for k in range(steps):
        _, rew, _, _, infos = env.step({"seeker_0": k % 13})
        out.append(np.concatenate([infos["seeker_0"]["estimate"].ravel(), [rew["seeker_0"]]]))
    return out
