"""The package re-exports its faces lazily: the physics and the filters import without
PettingZoo and without the env modules (docs/architecture.md), and every public name of
``import multiseek`` still works, ``multiseek.env`` the AEC factory included."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import multiseek

ROOT = str(Path(multiseek.__file__).resolve().parents[1])


def _run(code: str) -> subprocess.CompletedProcess[str]:
    """``code`` in a fresh interpreter that imports this checkout's multiseek."""
    path = os.pathsep.join(p for p in (ROOT, os.environ.get("PYTHONPATH")) if p)
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": path},
    )


def test_the_filters_and_the_world_import_without_pettingzoo_or_the_env() -> None:
    """With ``import pettingzoo`` failing, the particle filter and the world import and a
    filter runs; neither the env module nor the wrappers were imported along the way."""
    code = """
import sys
sys.modules["pettingzoo"] = None  # import pettingzoo raises ModuleNotFoundError
import numpy as np
from multiseek.belief.filters import ParticleFilter
import multiseek.world
from multiseek.config import ScenarioConfig
f = ParticleFilter(config=ScenarioConfig(n_particles=300), seed=3)
poses = np.array([[100.0, 100.0, 0.3], [50.0, 150.0, 1.0]])
for _ in range(3):
    f.predict(1.0)
    f.update(np.array([0.4, -1.2]), poses)
assert np.all(np.isfinite(f.estimate)) and f.estimate.shape == (4,), f.estimate
faces = ("multiseek.env", "multiseek.wrappers", "multiseek.vector")
loaded = [m for m in faces if m in sys.modules]
assert not loaded, loaded
assert sys.modules["pettingzoo"] is None
print("ok")
"""
    done = _run(code)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


def test_import_multiseek_registers_the_ids_and_loads_no_face() -> None:
    """``import multiseek`` registers both Gymnasium ids (string entry points) without importing
    a face; each re-exported name loads its module on first use, and ``multiseek.env`` stays the
    AEC factory once the submodule is imported (the submodule: ``sys.modules["multiseek.env"]``).
    """
    code = """
import sys, types
import gymnasium as gym
import multiseek
assert gym.registry["multiseek/Seeker-v0"].entry_point == "multiseek.wrappers:SeekerEnv"
assert gym.registry["multiseek/Target-v0"].entry_point == "multiseek.wrappers:TargetEnv"
faces = ("pettingzoo", "multiseek.env", "multiseek.wrappers", "multiseek.views", "multiseek.sim")
assert not [m for m in faces if m in sys.modules], [m for m in faces if m in sys.modules]
import multiseek.wrappers  # imports the submodule multiseek.env first
assert callable(multiseek.env) and not isinstance(multiseek.env, types.ModuleType)
assert multiseek.env is sys.modules["multiseek.env"].env
from multiseek import env, parallel_env, MultiSeekEnv, SeekerEnv, TargetEnv, BeliefView
assert multiseek.SeekerEnv is multiseek.wrappers.SeekerEnv
assert multiseek.ScenarioConfig is sys.modules["multiseek.config"].ScenarioConfig
assert multiseek.sim.Simulator is not None  # a submodule after a bare import multiseek
assert set(multiseek.__all__) <= set(dir(multiseek))
try:
    multiseek.no_such_name
except AttributeError:
    pass
else:
    raise AssertionError("no AttributeError")
e = gym.make("multiseek/Seeker-v0")
e.reset(seed=0)
print("ok")
"""
    done = _run(code)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


def test_every_public_name_resolves() -> None:
    """Each name of ``multiseek.__all__`` is an attribute of the package."""
    for name in multiseek.__all__:
        assert getattr(multiseek, name) is not None, name
    assert callable(multiseek.env) and callable(multiseek.parallel_env)
