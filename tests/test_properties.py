"""Property tests: over random configs and actions, no NaN or inf, observations in their space."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from hypothesis import given
from hypothesis import strategies as st

import multiseek
from multiseek.infos import EPISODE_KEYS

configs = st.fixed_dictionaries(
    {
        "n_seekers": st.integers(1, 3),
        "n_targets": st.integers(1, 2),
        "n_particles": st.integers(20, 400),
        "area_size": st.floats(50.0, 400.0),
        "target_motion": st.sampled_from(
            ["patrol", "constant_velocity", "stationary", "waypoints", "flee"]
        ),
        "sensor": st.sampled_from(["bearing", "fov"]),
        "action_mode": st.sampled_from(["discrete", "continuous"]),
        "obs_mode": st.sampled_from(["paper", "rich", "grid"]),
        "learned_target": st.booleans(),
        "resampler": st.sampled_from(["stratified", "systematic", "multinomial", "residual"]),
        "resample_ess": st.sampled_from([1.0, 0.5]),
        "motion_model": st.sampled_from(["cv", "manoeuvre"]),
        "particle_filter": st.sampled_from(["rao_blackwellised", "regularised", "bootstrap"]),
        "entropy_bins": st.integers(5, 30),
        "max_steps": st.integers(1, 30),
        "bearing_sigma_deg": st.floats(0.5, 30.0),
    }
)


def _finite(x) -> bool:
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return all(_finite(v) for v in x)
    if x is None or isinstance(x, (bool, str)):
        return True
    return bool(np.all(np.isfinite(np.asarray(x, dtype=np.float64))))


def _defined(infos: dict, first: bool, ended: bool) -> dict:
    """The infos without their values not defined yet, NaN by design (SPEC 5): the readings
    at reset, the episode_* metrics before the end (time_to_localize may never be)."""
    undefined = {"episode_time_to_localize"} | (set() if ended else set(EPISODE_KEYS))
    if first:
        undefined.add("measurement")
    return {a: {k: v for k, v in i.items() if k not in undefined} for a, i in infos.items()}


@given(config=configs, seed=st.integers(0, 2**16), data=st.data())
def test_no_nan_and_observations_inside_spaces(config: dict, seed: int, data) -> None:
    env = multiseek.parallel_env(**config)
    obs, infos = env.reset(seed=seed)
    for a, o in obs.items():
        assert env.observation_space(a).contains(o), a
    assert _finite(_defined(infos, first=True, ended=False))
    while env.agents:
        actions = {}
        for a in env.agents:
            space = env.action_space(a)
            if isinstance(space, spaces.Discrete):
                actions[a] = data.draw(st.integers(0, 12))
            else:
                x = data.draw(st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
                actions[a] = np.array(x, dtype=np.float32)
        obs, rewards, _, _, infos = env.step(actions)
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), (a, o)
        ended = not env.agents
        assert _finite(rewards) and _finite(_defined(infos, False, ended)) and _finite(obs)
        assert all(np.isfinite(v) for v in rewards.values())
