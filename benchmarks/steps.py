"""Steps the PettingZoo env (``single K``) or the batched core (``batched K B``) K times after a
warm-up; the driver of ``instructions.sh``."""

from __future__ import annotations

import sys

import numpy as np

from multiseek.config import ScenarioConfig

mode, k = sys.argv[1], int(sys.argv[2])
if mode == "single":
    from multiseek.env import MultiSeekEnv

    env = MultiSeekEnv(config=ScenarioConfig())
    env.reset(seed=0)
    for i in range(3 + k):
        env.step({"seeker_0": i % 13})
else:
    from multiseek.rng import spawn
    from multiseek.sim import Simulator
    from multiseek.world.dynamics import discrete_velocity

    b = int(sys.argv[3])
    sim = Simulator(ScenarioConfig(), b)
    sim.reset(spawn(0, b))
    rng = np.random.default_rng(0)
    for _ in range(2 + k):
        sim.step(discrete_velocity(rng.integers(0, 13, size=(b, 1))))
