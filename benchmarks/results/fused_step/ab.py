"""The fused bearing step (one kernel call for draws, predict, arctan2, weights and
resampling; ``bearing_step.patch``) against the separate kernel calls, in one process,
interleaved: least wall time per ``ParticleBelief.advance`` (B = 1, 2,000 particles) and the
same episode both ways, bit for bit. An experiment that was not kept (benchmarks/README.md).

    git apply benchmarks/results/fused_step/bearing_step.patch
    python benchmarks/results/fused_step/ab.py
    git apply -R benchmarks/results/fused_step/bearing_step.patch
"""

import os
import time

import numpy as np

from multiseek.env import MultiSeekEnv


def episode(fused: bool) -> list[np.ndarray]:
    os.environ["FUSED"] = "1" if fused else "0"
    env = MultiSeekEnv()
    env.reset(seed=3)
    out = []
    while env.agents:
        env.step({"seeker_0": 5})
        out.append(env.simulator.belief.state.copy())
    return out


same = all(np.array_equal(a, b) for a, b in zip(episode(False), episode(True), strict=True))
print("the same 100 steps, bit for bit:", same)
env = MultiSeekEnv()
env.reset(seed=0)
for _ in range(20):
    env.step({"seeker_0": 3})
sim = env.simulator
z, seekers = sim.measurements.copy(), sim.state.seekers.copy()
times: dict[bool, list[float]] = {True: [], False: []}
for rep in range(400):
    fused = rep % 2 == 0
    os.environ["FUSED"] = "1" if fused else "0"
    t = time.perf_counter()
    for _ in range(10):
        sim.belief.advance(sim.belief_rngs, 1.0, z, seekers, sim.sensor, 3.0)
    times[fused].append((time.perf_counter() - t) / 10 * 1e6)
for fused in (True, False):
    v = np.array(times[fused])
    print(
        f"{'fused' if fused else 'separate':9s} least {v.min():6.1f} us, 10th percentile "
        f"{np.percentile(v, 10):6.1f}, median {np.median(v):6.1f} (200 samples of 10 advances)"
    )
