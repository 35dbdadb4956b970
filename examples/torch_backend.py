"""The batched core on the torch backend: 256 environments of the paper's scenario stepped
together, on CUDA when torch sees a GPU, else on the CPU, beside the numpy backend.

    python examples/torch_backend.py [--batch 256] [--steps 100]

The same scenario and the same seeds on both backends: the worlds (targets, readings) are the
same, only the filters' random draws differ, so the mean entropy and tracking error agree in
distribution, not number for number.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from multiseek import ScenarioConfig
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity


def run(config: ScenarioConfig, batch: int, steps: int) -> tuple[float, float, float]:
    """Env-steps per second, mean entropy (nats) and mean tracking error (m) over the run."""
    sim = Simulator(config, batch)
    sim.reset(spawn(0, batch))
    actions = np.random.default_rng(0).integers(0, 13, size=(steps, batch, config.n_seekers))
    entropy, error = [], []
    sim.step(discrete_velocity(actions[0]))  # untimed: the backend's first call warms it up
    sim.reset(spawn(0, batch))
    start = time.perf_counter()
    for k in range(steps):
        sim.step(discrete_velocity(actions[k]))
        entropy.append(sim.entropy.mean())
        error.append(sim.tracking_error.mean())
    rate = batch * steps / (time.perf_counter() - start)
    return rate, float(np.mean(entropy)), float(np.mean(error))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--steps", type=int, default=100)
    args = parser.parse_args()
    device = "cuda" if torch.cuda.is_available() else "cpu"
    print(f"{'backend':14s} {'env-steps/s':>12s} {'entropy (nats)':>15s} {'error (m)':>10s}")
    for backend, dev in (("numpy", "cpu"), ("torch", device)):
        rate, entropy, error = run(
            ScenarioConfig(backend=backend, device=dev), args.batch, args.steps
        )
        print(f"{backend + ' ' + dev:14s} {rate:12.0f} {entropy:15.3f} {error:10.2f}")


if __name__ == "__main__":
    main()
