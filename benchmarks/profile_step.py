"""Profile of the PettingZoo env's step (cProfile, by own time) or of the batched core's phases
(CPU time per env-step of each particle-filter phase, summed over the pool's threads, mean
over steps; the kernel-path and the numpy-path phases, whichever ran).

    python benchmarks/profile_step.py single
    python benchmarks/profile_step.py split                # the env's step, part by part
    python benchmarks/profile_step.py phases 256           # threads as configured
    MULTISEEK_THREADS=1 python benchmarks/profile_step.py phases 256
    MULTISEEK_KERNELS=0 python benchmarks/profile_step.py phases 256   # the numpy passes
"""

from __future__ import annotations

import collections
import cProfile
import functools
import math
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
from multiseek.world import kernels as world_kernels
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


def split(samples: int = 150, steps: int = 20) -> None:
    """Wall time per step of each part of the PettingZoo env's step, in its own loop (caches
    as the step leaves them, unlike a part timed alone), in the fastest of ``samples`` runs of
    ``steps`` steps: the compiled kernels (belief and world), the methods around them, and
    what remains (the glue: checks, small arrays, dicts)."""
    times: dict[str, float] = collections.defaultdict(float)

    def timed(owner: Any, name: str, label: str, table: bool = False) -> None:
        f: Callable[..., Any] = owner[name] if table else getattr(owner, name)

        def g(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            out = f(*a, **k)
            times[label] += time.perf_counter() - t0
            return out

        if table:
            owner[name] = g
        else:
            setattr(owner, name, g)

    env = MultiSeekEnv(config=ScenarioConfig())
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(200):  # untimed: kernels loaded
        if not env.agents:
            env.reset()
        env.step({"seeker_0": int(rng.integers(0, 13))})
    for owner, names in (
        (MultiSeekEnv, ("step", "_parse_actions", "_observations", "_infos")),
        (Simulator, ("step_unchecked", "_refresh")),
        (particle.ParticleBelief, ("advance",)),
    ):
        for name in names:
            timed(owner, name, f"{owner.__name__}.{name}")
    for table, prefix in ((kernels.get(), "kernel"), (world_kernels.get(), "world kernel")):
        for name in list(table):
            timed(table, name, f"{prefix} {name}", table=True)
    best: tuple[float, dict[str, float]] = (math.inf, {})
    for k in range(samples):
        times.clear()
        for _ in range(steps):
            if not env.agents:
                env.reset(seed=k)
            env.step({"seeker_0": int(rng.integers(0, 13))})
        if times["MultiSeekEnv.step"] < best[0]:
            best = (times["MultiSeekEnv.step"], dict(times))
    parts = {name: v / steps * 1e6 for name, v in best[1].items()}
    compiled = sum(v for name, v in parts.items() if name.startswith(("kernel", "world")))
    print(f"kernels: {kernels.describe()}; the fastest of {samples} runs of {steps} steps")
    for name, v in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"{name:42s} {v:8.1f} us per step")
    step = parts["MultiSeekEnv.step"]
    print(f"{'compiled kernels, all':42s} {compiled:8.1f} us per step")
    print(f"{'the rest (Python, numpy, dicts)':42s} {step - compiled:8.1f} us per step")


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
        "_bearing_step_compiled",  # all of the step's kernels (kernels.bearing_step)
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
    elif len(sys.argv) > 1 and sys.argv[1] == "split":
        split()
    else:
        single()
