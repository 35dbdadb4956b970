"""Per-step cost that survives a loaded machine: the minimum over many short samples of the
CPU time (``time.process_time``, all threads) and of the wall time.

    python benchmarks/cpu_min.py single          # the PettingZoo env, us per step
    python benchmarks/cpu_min.py batched 256     # the batched core, us CPU per env-step

Compare two trees in one sitting with ``PYTHONPATH=<tree> python benchmarks/cpu_min.py ...``.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

import multiseek
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity


def single(samples: int = 60, steps: int = 20) -> dict[str, float]:
    env = MultiSeekEnv(config=ScenarioConfig())
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    cpu = wall = float("inf")
    for k in range(samples):
        t0, w0 = time.process_time(), time.perf_counter()
        for _ in range(steps):
            if not env.agents:
                env.reset(seed=k)
            env.step({"seeker_0": int(rng.integers(0, 13))})
        cpu = min(cpu, (time.process_time() - t0) / steps)
        wall = min(wall, (time.perf_counter() - w0) / steps)
    return {"single_us_cpu_min": cpu * 1e6, "single_us_wall_min": wall * 1e6}


def batched(b: int = 256, samples: int = 15) -> dict[str, float]:
    sim = Simulator(ScenarioConfig(), b)
    sim.reset(spawn(0, b))
    rng = np.random.default_rng(0)
    cpu = wall = float("inf")
    for _ in range(samples):
        u = discrete_velocity(rng.integers(0, 13, size=(b, 1)))
        t0, w0 = time.process_time(), time.perf_counter()
        sim.step(u)
        cpu = min(cpu, time.process_time() - t0)
        wall = min(wall, time.perf_counter() - w0)
    return {"B": b, "cpu_us_per_env_step": cpu / b * 1e6, "wall_env_steps_per_s": b / wall}


if __name__ == "__main__":
    mode = sys.argv[1] if len(sys.argv) > 1 else "single"
    out = single() if mode == "single" else batched(int(sys.argv[2]) if len(sys.argv) > 2 else 256)
    out = {k: round(v, 2) for k, v in out.items()}
    print(json.dumps({"tree": multiseek.__file__.rsplit("/", 2)[0], **out}))
