"""What ``multiseek bench`` measures (SPEC 7): the PettingZoo env at B = 1 (one seeker, patrol
target, random discrete actions), the batched core at B = 256, and one particle-filter update
(predict, weight, resample) at 2000 particles. Wall-clock figures on this machine."""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity


def single_env_steps_per_s(config: ScenarioConfig, episodes: int = 20, seed: int = 0) -> float:
    """Steps per second of the PettingZoo env under random discrete actions."""
    env = MultiSeekEnv(config=config)
    rng = np.random.default_rng(seed)
    steps = 0
    start = time.perf_counter()
    for k in range(episodes):
        env.reset(seed=seed + k)
        while env.agents:
            env.step({a: int(rng.integers(0, 13)) for a in env.agents})
            steps += 1
    return steps / (time.perf_counter() - start)


def batched_env_steps_per_s(
    config: ScenarioConfig, batch_size: int = 256, steps: int = 100, seed: int = 0
) -> float:
    """Environment-steps per second of the batched core at ``batch_size``."""
    sim = Simulator(config, batch_size)
    rng = np.random.default_rng(seed)
    generators = spawn(seed, batch_size)
    sim.reset(generators)
    start = time.perf_counter()
    for k in range(steps):
        if k and k % config.max_steps == 0:
            sim.reset(generators)
        sim.step(discrete_velocity(rng.integers(0, 13, size=(batch_size, config.n_seekers))))
    return batch_size * steps / (time.perf_counter() - start)


def pf_update_us(config: ScenarioConfig, repeats: int = 500, seed: int = 0) -> float:
    """Median microseconds of one filter update (predict, weight, resample) at B = 1."""
    sim = Simulator(config, 1)
    sim.reset(spawn(seed, 1))
    belief, sensor, rngs = sim.belief, sim.sensor, sim.belief_rngs
    z = sensor.sample(sim.rngs, sim.state.seekers, sim.state.targets)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        belief.predict(rngs, config.dt)
        belief.update(rngs, z, sim.state.seekers, sensor)
        belief.resample(rngs)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def machine() -> str:
    """A one-line description of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"
    )


def run(
    batch_size: int = 256, episodes: int = 20, config: ScenarioConfig | None = None
) -> dict[str, Any]:
    """Every figure of ``multiseek bench`` as the SPEC's JSON."""
    config = config or ScenarioConfig()
    return {
        "single_env_steps_per_s": single_env_steps_per_s(config, episodes),
        "batched_env_steps_per_s": batched_env_steps_per_s(config, batch_size),
        "batch_size": batch_size,
        "particles": config.n_particles,
        "pf_update_us": pf_update_us(config),
        "machine": machine(),
    }
