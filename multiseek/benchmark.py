"""What ``multiseek bench`` measures (SPEC 7): the PettingZoo env at B = 1 (one seeker, patrol
target, random discrete actions), the batched core at B = 256, and one particle-filter update
(predict, weight, resample) at 2000 particles. Wall-clock figures on this machine; with
``repeats`` the median of that many runs. ``peer_steps_per_s`` runs the source paper's own
simulator (the PyPI package ``pyfebol``, if installed) on the same scenario in a subprocess
(``peer_error`` in the figures when it does not run)."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from typing import Any

import numpy as np

from multiseek.belief import kernels, particle
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity


def single_env_steps_per_s(config: ScenarioConfig, episodes: int = 20, seed: int = 0) -> float:
    """Steps per second of the PettingZoo env under random discrete actions."""
    env = MultiSeekEnv(config=config)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed + episodes)  # one untimed episode: compiled kernels loaded, caches warm
    while env.agents:
        env.step({a: int(rng.integers(0, 13)) for a in env.agents})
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
    sim.reset(spawn(seed + batch_size, batch_size))
    for _ in range(5):  # untimed: compiled kernels loaded, buffers allocated
        sim.step(discrete_velocity(rng.integers(0, 13, size=(batch_size, config.n_seekers))))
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


#: the ufunc loops the particle filter's step calls whose SIMD variant numpy picks by CPU:
#: ``(name, type signature)`` (float32 ``arctan2`` and ``exp``, float64 ``log``/``sin``/``cos``)
FILTER_UFUNC_LOOPS = (
    ("arctan2", "fff"),
    ("log", "dd"),
    ("sin", "dd"),
    ("cos", "dd"),
    ("exp", "ff"),
)


def numpy_dispatch(loops: tuple[tuple[str, str], ...] = FILTER_UFUNC_LOOPS) -> str:
    """The SIMD targets numpy runs on this CPU for ``loops``, space-separated (``X86_V4``:
    AVX-512, ``X86_V3``: AVX2, ``baseline(...)``; ``?`` where numpy does not say), from
    ``numpy.lib.introspect.opt_func_info``. Their results differ in the last bits between
    targets, so the same seeds give the same episodes bit for bit only on CPUs of one
    dispatch."""
    from numpy.lib.introspect import opt_func_info

    targets = []
    for name, signature in loops:
        info = opt_func_info(func_name=f"^{name}$").get(name, {})
        targets.append(str(info.get(signature, {}).get("current", "?")))
    return " ".join(targets)


def machine() -> str:
    """A one-line description of this machine (with numpy's SIMD targets of the filter's
    ufuncs, ``numpy_dispatch``)."""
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
        f" (SIMD of arctan2/log/sin/cos/exp: {numpy_dispatch()})"
    )


# the peer loop of shared/benchmarks/pyfebol_loop.py (the only copy in this repo): the
# paper's scenario in pyfebol 0.5.4, random discrete actions; prints steps per second last
PEER_LOOP = """
import random, sys, time
import numpy as np
from PyFEBOL import cost, drone, filter, policy, searchdomain, sensor
np.random.seed(0); random.seed(0)
PARTICLES, EPISODES = int(sys.argv[1]), int(sys.argv[2])
def make():
    choices = {(0.1, 0.1): [(1.7, 0), (0, 1.7)], (0.9, 0.1): [(-1.7, 0), (0, 1.7)],
               (0.1, 0.9): [(1.7, 0), (0, -1.7)], (0.9, 0.9): [(-1.7, 0), (0, -1.7)]}
    init = random.choice(list(choices))
    dx, dy = random.choice(choices[init])
    m = searchdomain.SearchDomain(200, policy=policy.ConstantVelocityPolicy(dx, dy, maxStep=1.7),
                                  init=init)
    s = sensor.BearingOnlySensor(5.0)
    f = filter.ParticleFilter(m, 50, s, 2.0, PARTICLES)
    d = drone.Drone(100, 100, 60, 5.0, 15.0, s, m)
    p = policy.RLPolicy(d.maxStep, 12, headings=None)
    c = cost.WeightedThresholdCostModel(15, 0, 0, 1, 1, 0)
    return m, s, f, d, p, c
n = 0
t0 = time.perf_counter()
for _ in range(EPISODES):
    m, s, f, d, p, c = make()
    for _ in range(100):
        a = random.choice(p.actions)
        d.act(a); m.moveTarget()
        o = s.observe(m.getTheta(), d.getPose())
        f.update(d.getPose(), o); c.getCost(m, d, f, a)
        n += 1
print(f"{n / (time.perf_counter() - t0):.1f}")
"""


def peer_loop(particles: int = 2000, episodes: int = 5) -> tuple[float | None, str | None]:
    """Steps per second of the pyfebol loop (the source paper's simulator) and None, or None
    and why it does not run here (the last line of its error: pyfebol or one of its
    dependencies missing, say)."""
    proc = subprocess.run(
        [sys.executable, "-c", PEER_LOOP, str(particles), str(episodes)],
        capture_output=True,
        text=True,
        check=False,
    )
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        errors = proc.stderr.strip().splitlines()
        return None, errors[-1] if errors else f"exit status {proc.returncode}, no output"
    return float(lines[-1]), None


def run(
    batch_size: int = 256,
    episodes: int = 20,
    config: ScenarioConfig | None = None,
    repeats: int = 1,
    peer: bool = False,
) -> dict[str, Any]:
    """Every figure of ``multiseek bench`` as the SPEC's JSON (medians over ``repeats`` runs);
    with ``peer`` also the pyfebol loop and the ratio of the single env to it (and
    ``peer_error``, the reason, when the loop does not run)."""
    config = config or ScenarioConfig()
    single, batched, peer_runs = [], [], []
    peer_error = None
    for _ in range(repeats):
        single.append(single_env_steps_per_s(config, episodes))
        batched.append(batched_env_steps_per_s(config, batch_size))
        if peer:
            figure, failure = peer_loop(config.n_particles)
            if figure is not None:
                peer_runs.append(figure)
            peer_error = peer_error or failure
    result: dict[str, Any] = {
        "single_env_steps_per_s": statistics.median(single),
        "batched_env_steps_per_s": statistics.median(batched),
        "batch_size": batch_size,
        "particles": config.n_particles,
        "particle_filter": config.particle_filter,
        "pf_update_us": pf_update_us(config),
        "backend": config.backend,
        "device": config.device,
        "threads": particle.get_num_threads(),
        "kernels": kernels.describe() if config.backend == "numpy" else "n/a",
        "repeats": repeats,
        "load_average": round(os.getloadavg()[0], 2),
        "machine": machine(),
    }
    if config.backend == "torch":
        import torch

        result["torch"] = torch.__version__
        result["torch_threads"] = torch.get_num_threads()
        if config.device.startswith("cuda"):
            result["device_name"] = torch.cuda.get_device_name(torch.device(config.device))
    if peer:
        result["peer_steps_per_s"] = statistics.median(peer_runs) if peer_runs else None
        result["single_env_vs_peer"] = (
            result["single_env_steps_per_s"] / result["peer_steps_per_s"] if peer_runs else None
        )
        if not peer_runs:  # why not (pip install pyfebol==0.5.4 and its dependencies)
            result["peer_error"] = peer_error
    return result
