"""The standalone ``ParticleFilter`` driven as filterpy's filters are: wall-clock microseconds
of one ``predict(1.0)`` then ``update(z, poses)`` (one seeker, 2,000 particles, the default
filter), the least and the median of 7 samples of 200 steps each.

    python benchmarks/standalone_filter.py
    bash benchmarks/standalone_filter_ab.sh BASE_COMMIT OUT.jsonl  # an earlier tree beside it
"""

from __future__ import annotations

import json
import time

import numpy as np

import multiseek
from multiseek.belief.filters import ParticleFilter


def main(samples: int = 7, steps: int = 200) -> dict[str, float | str]:
    f = ParticleFilter(n_particles=2000, seed=0)
    poses = np.array([[100.0, 100.0, 0.3]])
    rng = np.random.default_rng(0)
    for _ in range(20):  # untimed: kernels loaded, buffers made
        f.predict(1.0)
        f.update([rng.uniform(0.0, 2 * np.pi)], poses)
    times = []
    for _ in range(samples):
        t0 = time.perf_counter()
        for _ in range(steps):
            f.predict(1.0)
            f.update([0.5 + 0.01 * rng.standard_normal()], poses)
        times.append((time.perf_counter() - t0) / steps * 1e6)
    return {
        "tree": multiseek.__file__.rsplit("/", 2)[0],
        "step_us_min": round(min(times), 1),
        "step_us_median": round(float(np.median(times)), 1),
    }


if __name__ == "__main__":
    print(json.dumps(main()))
