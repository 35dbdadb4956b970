"""Profile of the PettingZoo env's step (cProfile, by own time) or of the batched core's phases
(wall time per env-step of each particle-filter phase, minimum over steps).

    python benchmarks/profile_step.py single
    python benchmarks/profile_step.py phases 16
"""

from __future__ import annotations

import collections
import cProfile
import functools
import pstats
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from multiseek.belief import particle
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity


def single(steps: int = 1000) -> None:
    env = MultiSeekEnv(config=ScenarioConfig())
    rng = np.random.default_rng(0)

    def run(n: int) -> None:
        env.reset(seed=0)
        for _ in range(n):
            if not env.agents:
                env.reset()
            env.step({"seeker_0": int(rng.integers(0, 13))})

    run(200)
    prof = cProfile.Profile()
    prof.enable()
    run(steps)
    prof.disable()
    pstats.Stats(prof).sort_stats("tottime").print_stats(25)


def phases(b: int, steps: int = 150) -> None:
    particle.set_num_threads(1)
    times: dict[str, list[float]] = collections.defaultdict(list)

    def timed(owner: Any, name: str) -> None:
        f: Callable[..., Any] = getattr(owner, name)

        @functools.wraps(f)
        def g(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            out = f(*a, **k)
            times[name].append(time.perf_counter() - t0)
            return out

        setattr(owner, name, g)

    for name in ("_predict_chunk", "_update_chunk", "_resample_chunk", "advance"):
        timed(particle.ParticleBelief, name)
    for name in ("standard_normal_f32", "uniform", "_summaries_of"):
        timed(particle, name)
    timed(Simulator, "step")
    sim = Simulator(ScenarioConfig(), b)
    sim.reset(spawn(0, b))
    rng = np.random.default_rng(0)
    for k in range(steps):
        if k and k % 100 == 0:
            sim.reset(spawn(k, b))
        sim.step(discrete_velocity(rng.integers(0, 13, size=(b, 1))))
    for name, v in times.items():
        print(f"{name:22s} {min(v[5:]) * 1e6 / b:8.2f} us per env-step (min over steps)")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "phases":
        phases(int(sys.argv[2]) if len(sys.argv) > 2 else 16)
    else:
        single()
