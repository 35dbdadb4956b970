"""Readings and checks shared by the tests of the standalone filters (EKF, UKF, particle)."""

from __future__ import annotations

import numpy as np

from multiseek.world.sensors import BearingSensor, wrap_2pi

SIGMA = np.radians(5.0)
_GEOMETRY = BearingSensor(float(SIGMA))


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
