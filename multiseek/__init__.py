"""multiseek: drone radio source seeking with bearing-only antennas.

The PettingZoo env (``parallel_env``, ``env``), the Gymnasium faces (``SeekerEnv``,
``TargetEnv``, registered as ``multiseek/Seeker-v0`` and ``multiseek/Target-v0``), the scenario
(``ScenarioConfig``) and the batched core (``multiseek.sim.Simulator``).
"""

from __future__ import annotations

import gymnasium as _gym

from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv, env, parallel_env
from multiseek.views import BeliefView
from multiseek.wrappers import SeekerEnv, TargetEnv

__version__ = "0.1.0"

__all__ = [
    "BeliefView",
    "MultiSeekEnv",
    "ScenarioConfig",
    "SeekerEnv",
    "TargetEnv",
    "__version__",
    "env",
    "parallel_env",
]

for _id, _entry in (
    ("multiseek/Seeker-v0", "multiseek.wrappers:SeekerEnv"),
    ("multiseek/Target-v0", "multiseek.wrappers:TargetEnv"),
):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point=_entry)
