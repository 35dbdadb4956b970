"""Profile of the PettingZoo env's step (cProfile, by own time) or of the batched core's phases
(CPU time per env-step of each particle-filter phase, summed over the pool's threads, mean
over steps; the kernel-path and the numpy-path phases, whichever ran).

    python benchmarks/profile_step.py single
    python benchmarks/profile_step.py phases 256           # threads as configured
    MULTISEEK_THREADS=1 python benchmarks/profile_step.py phases 256
    MULTISEEK_KERNELS=0 python benchmarks/profile_step.py phases 256   # the numpy passes
"""

from __future__ import annotations

import collections
import cProfile
import functools
import pstats
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from multiseek.belief import kernels, particle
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
    times: dict[str, float] = collections.defaultdict(float)
    lock = threading.Lock()

    def timed(owner: Any, name: str) -> None:
        f: Callable[..., Any] = getattr(owner, name)

        @functools.wraps(f)
        def g(*a: Any, **k: Any) -> Any:
            t0 = time.thread_time()
            out = f(*a, **k)
            with lock:
                times[name] += time.thread_time() - t0
            return out

        setattr(owner, name, g)

    for name in (
        "_predict_chunk",  # numpy path: draws and arithmetic; kernel path: calls the next
        "_predict_compiled",  # draws, Box-Muller, predict (and the bearing offsets)
        "_weigh_bearing_compiled",  # the above, arctan2, residuals, relative weights, exp
        "_log_weights_chunk",  # numpy path: the likelihood (and re-draws)
        "_update_chunk",  # numpy path: the normalisation
        "_resample_chunk",
        "_resample_compiled",  # normalisation, uniforms, resampling, entropy, mean, mass
    ):
        timed(particle.ParticleBelief, name)
    for name in ("standard_normal_f32", "uniform", "_summaries_of"):
        timed(particle, name)
    sim = Simulator(ScenarioConfig(), b)
    sim.reset(spawn(0, b))
    rng = np.random.default_rng(0)
    for _ in range(5):  # untimed: kernels loaded
        sim.step(discrete_velocity(rng.integers(0, 13, size=(b, 1))))
    times.clear()
    cpu, wall = time.process_time(), time.perf_counter()
    for k in range(steps):
        if k and k % 100 == 0:
            sim.reset(spawn(k, b))
        sim.step(discrete_velocity(rng.integers(0, 13, size=(b, 1))))
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    print(f"kernels: {kernels.describe()}, threads: {particle.get_num_threads()}, B = {b}")
    for name, v in times.items():
        print(f"{name:26s} {v / steps / b * 1e6:8.2f} us CPU per env-step")
    print(f"{'whole step (process CPU)':26s} {cpu / steps / b * 1e6:8.2f} us per env-step")
    print(f"{'whole step (wall)':26s} {wall / steps / b * 1e6:8.2f} us per env-step")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "phases":
        phases(int(sys.argv[2]) if len(sys.argv) > 2 else 16)
    else:
        single()
