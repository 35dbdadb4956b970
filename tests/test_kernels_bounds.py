"""The compiled kernels index only inside their arrays: numba checks no bounds by default, so
a buffer sized for other shapes would be written past silently. Here every kernel runs once
more, compiled with ``NUMBA_BOUNDSCHECK=1`` in a fresh process (its own kernel cache), over
the shapes the env and the standalone filter give them."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from multiseek.belief import kernels

SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from multiseek.belief import kernels
    from multiseek.belief.filters import ParticleFilter
    from multiseek.config import ScenarioConfig
    from multiseek.rng import spawn
    from multiseek.sim import Simulator
    from multiseek.world.dynamics import discrete_velocity

    assert kernels.enabled()
    cases = [
        dict(),
        dict(n_seekers=2, obs_mode="rich", resampler="stratified"),
        dict(n_seekers=3, n_targets=2, particle_filter="regularised"),
        dict(n_targets=2, particle_filter="bootstrap", resampler="stratified"),
        dict(n_seekers=2, motion_model="manoeuvre"),
        dict(sensor="fov"),
    ]
    for fields in cases:
        config = ScenarioConfig(n_particles=300, max_steps=12, **fields)
        sim = Simulator(config, 5)
        sim.reset(spawn(1, 5))
        rng = np.random.default_rng(2)
        for _ in range(12):
            sim.step(discrete_velocity(rng.integers(0, 13, size=(5, config.n_seekers))))
        assert np.isfinite(sim.belief.estimate()).all(), fields
    poses = np.array([[100.0, 100.0, 0.3], [50.0, 150.0, 1.0], [160.0, 40.0, 2.0]])
    for s in (1, 3, 2):  # readings of more seekers than the config's one, then fewer again
        f = ParticleFilter(n_particles=300, seed=s)
        for _ in range(5):
            f.predict(1.0)
            f.update(np.full(s, 0.5), poses[:s])
        assert np.isfinite(f.estimate).all()
    print("in bounds")
    """
)


def test_kernels_stay_in_bounds(tmp_path: Path) -> None:
    if not kernels.available():
        pytest.skip("numba not installed")
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "in bounds" in done.stdout
