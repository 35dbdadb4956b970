"""The standalone filters driven as filterpy's are: wall-clock microseconds of one
``predict(1.0)`` then ``update(z, poses)`` of ``ParticleFilter`` (one seeker, 2,000 particles,
the default filter), ``BearingEKF`` and ``BearingUKF`` (two seekers), the least and the median
of 7 samples of 200 steps each.

    python benchmarks/standalone_filter.py
    bash benchmarks/standalone_filter_ab.sh BASE_COMMIT OUT.jsonl  # an earlier tree beside it
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

import multiseek
from multiseek.belief import BearingEKF, ParticleFilter
from multiseek.belief.ukf import BearingUKF


def step_us(f: Any, poses: np.ndarray, samples: int = 7, steps: int = 200) -> tuple[float, float]:
    """Least and median microseconds of ``f.predict(1.0); f.update(z, poses)``."""
    rng = np.random.default_rng(0)
    base = np.linspace(0.5, 1.0, len(poses))
    for _ in range(20):  # untimed: kernels loaded, buffers made
        f.predict(1.0)
        f.update(base + 0.01 * rng.standard_normal(len(poses)), poses)
    times = []
    for _ in range(samples):
        t0 = time.perf_counter()
        for _ in range(steps):
            f.predict(1.0)
            f.update(base + 0.01 * rng.standard_normal(len(poses)), poses)
        times.append((time.perf_counter() - t0) / steps * 1e6)
    return round(min(times), 1), round(float(np.median(times)), 1)


def main() -> dict[str, Any]:
    one = np.array([[100.0, 100.0, 0.3]])
    two = np.array([[100.0, 100.0, 0.3], [50.0, 150.0, 1.0]])
    out: dict[str, Any] = {"tree": multiseek.__file__.rsplit("/", 2)[0]}
    out["step_us_min"], out["step_us_median"] = step_us(
        ParticleFilter(n_particles=2000, seed=0), one
    )
    for name, f in (("ekf", BearingEKF()), ("ukf", BearingUKF())):
        out[f"{name}_step_us_min"], out[f"{name}_step_us_median"] = step_us(f, two)
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
