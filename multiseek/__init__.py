"""multiseek: drone radio source seeking with bearing-only antennas.

The PettingZoo env (``parallel_env``, ``env``), the Gymnasium faces (``SeekerEnv``,
``TargetEnv``, registered as ``multiseek/Seeker-v0`` and ``multiseek/Target-v0``), the scenario
(``ScenarioConfig``) and the batched core (``multiseek.sim.Simulator``).

The faces are re-exported lazily (PEP 562): ``import multiseek`` imports only Gymnasium, to
register the two ids with string entry points, so that the physics and the filters
(``multiseek.world``, ``multiseek.belief``) import without PettingZoo and without the env
modules. ``multiseek.parallel_env`` and the other names load their module on first use.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import TYPE_CHECKING, Any

import gymnasium as _gym

if TYPE_CHECKING:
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

# Each re-exported name and the module that defines it, imported on first access.
_LAZY = {
    "BeliefView": "multiseek.views",
    "MultiSeekEnv": "multiseek.env",
    "ScenarioConfig": "multiseek.config",
    "SeekerEnv": "multiseek.wrappers",
    "TargetEnv": "multiseek.wrappers",
    "env": "multiseek.env",
    "parallel_env": "multiseek.env",
}


def __getattr__(name: str) -> Any:
    """A re-exported name, its module imported now; else a submodule not yet imported
    (``multiseek.sim`` after a bare ``import multiseek``, as the eager imports allowed)."""
    source = _LAZY.get(name)
    if source is not None:
        value = getattr(importlib.import_module(source), name)
        globals()[name] = value
        return value
    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package's module type: the name ``multiseek.env`` stays the AEC factory ``env``.

    Importing the submodule ``multiseek.env`` makes the import system bind it as the package's
    attribute ``env``; this binds the submodule's ``env`` function in its place, as the eager
    ``from multiseek.env import env`` did. The submodule is ``sys.modules["multiseek.env"]``.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "env" and isinstance(value, types.ModuleType):
            value = value.env
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

for _id, _entry in (
    ("multiseek/Seeker-v0", "multiseek.wrappers:SeekerEnv"),
    ("multiseek/Target-v0", "multiseek.wrappers:TargetEnv"),
):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point=_entry)
