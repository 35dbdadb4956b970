"""The batched core on each backend and thread layout: best and median wall time of a step and
the least CPU time per env-step.

    python benchmarks/backends.py [--batch 256] [--steps 60]

Each layout runs in a fresh subprocess (thread counts are fixed per process): numpy (chunks on
``MULTISEEK_THREADS`` threads), and torch with its chunks on our threads or in one chunk, with
torch's intra-op threads at 2 or 1. Random discrete actions, 2000 particles, the first 5 steps
not timed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = """
import json, sys, time
import numpy as np
import torch
from multiseek.belief import particle
from multiseek.config import ScenarioConfig
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity
backend = sys.argv[1]
batch, steps, torch_threads = (int(x) for x in sys.argv[2:5])
torch.set_num_threads(torch_threads)
sim = Simulator(ScenarioConfig(backend=backend), batch)
sim.reset(spawn(0, batch))
rng = np.random.default_rng(0)
wall, cpu = [], []
for k in range(steps + 5):
    u = discrete_velocity(rng.integers(0, 13, size=(batch, 1)))
    t0, c0 = time.perf_counter(), time.process_time()
    sim.step(u)
    if k >= 5:
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
print(json.dumps({"best": batch / min(wall), "median": batch / float(np.median(wall)),
                  "cpu_us": min(cpu) * 1e6 / batch}))
"""

LAYOUTS = [
    ("numpy, chunks on 2 threads", "numpy", 2, "2"),
    ("torch, chunks on 2 threads, intra-op 2 (default)", "torch", 2, "2"),
    ("torch, chunks on 2 threads, intra-op 1", "torch", 1, "2"),
    ("torch, one chunk, intra-op 2", "torch", 2, "1"),
    ("torch, one chunk, intra-op 1", "torch", 1, "1"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--steps", type=int, default=60)
    args = parser.parse_args()
    print(f"B = {args.batch}, load average {os.getloadavg()[0]:.2f}")
    print(f"{'layout':52s} {'best':>8s} {'median':>8s} {'CPU us/env-step':>16s}")
    for name, backend, torch_threads, threads in LAYOUTS:
        env = {**os.environ, "MULTISEEK_THREADS": threads}
        argv = [backend, str(args.batch), str(args.steps), str(torch_threads)]
        cmd = [sys.executable, "-c", CHILD, *argv]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        print(f"{name:52s} {r['best']:8.0f} {r['median']:8.0f} {r['cpu_us']:16.1f}")


if __name__ == "__main__":
    main()
