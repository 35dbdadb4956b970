"""Env-steps per second of ``SeekerVecEnv`` (one batched core) against SB3's ``DummyVecEnv`` of
``SeekerEnv`` copies, random discrete actions: ``python benchmarks/vector_throughput.py 8``."""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

import multiseek
from multiseek.vector import SeekerVecEnv


def rate(venv, k: int, steps: int = 300) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    venv.reset()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        venv.step(rng.integers(0, 13, size=k))
    return k * steps / (time.perf_counter() - t0), (time.process_time() - c0) / (k * steps) * 1e6


if __name__ == "__main__":
    k = int(sys.argv[1]) if len(sys.argv) > 1 else 8
    ours = rate(SeekerVecEnv(k, seed=0), k)
    dummy = rate(DummyVecEnv([lambda: multiseek.SeekerEnv() for _ in range(k)]), k)
    print(
        json.dumps(
            {
                "num_envs": k,
                "SeekerVecEnv_steps_per_s": round(ours[0]),
                "SeekerVecEnv_cpu_us_per_step": round(ours[1], 1),
                "DummyVecEnv_steps_per_s": round(dummy[0]),
                "DummyVecEnv_cpu_us_per_step": round(dummy[1], 1),
            }
        )
    )
