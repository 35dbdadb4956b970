"""TorchRL drives multiseek: the PettingZoo env through TorchRL's own ``PettingZooWrapper``
(its specs come from ``reset``'s infos), and the batched ``MultiSeekTorchEnv``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import multiseek
from multiseek.infos import EPISODE_KEYS
from multiseek.metrics import METRIC_NAMES

pytest.importorskip("torchrl")

from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

CASES = [
    {"n_seekers": 1, "action_mode": "discrete"},
    {"n_seekers": 2, "action_mode": "continuous"},
    {"n_seekers": 2, "action_mode": "discrete", "learned_target": True},
    {"n_seekers": 1, "action_mode": "continuous", "learned_target": True},
]
SMALL = {"max_steps": 6, "n_particles": 200}


def _signature(info: dict[str, Any]) -> dict[str, tuple[type, tuple[int, ...], str]]:
    """Each key's Python type, shape and dtype (numbers and arrays only)."""
    out = {}
    for key, value in info.items():
        assert isinstance(value, (bool, int, float, np.ndarray)), (key, type(value))
        arr = np.asarray(value)
        out[key] = (type(value), arr.shape, arr.dtype.str)
    return out


@pytest.mark.parametrize("kwargs", CASES)
def test_infos_keep_reset_keys_shapes_and_dtypes_every_step(kwargs: dict[str, Any]) -> None:
    env = multiseek.parallel_env(**SMALL, **kwargs)
    _, infos = env.reset(seed=2)
    expected = {a: _signature(i) for a, i in infos.items()}
    for a in env.seekers:
        assert np.all(np.isnan(infos[a]["measurement"]))
    assert all(math.isnan(i[k]) for i in infos.values() for k in EPISODE_KEYS)
    rng = np.random.default_rng(0)
    for a in env.agents:
        env.action_space(a).seed(int(rng.integers(2**31)))
    while env.agents:
        _, _, _, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert {a: _signature(i) for a, i in infos.items()} == expected
        for a in env.seekers:
            assert np.all(np.isfinite(infos[a]["measurement"]))
        if not all(truncs.values()):
            assert all(math.isnan(i[k]) for i in infos.values() for k in EPISODE_KEYS)
    metrics = env.episode_metrics()
    for info in infos.values():
        for name in METRIC_NAMES:
            value = metrics[name]
            got = info[f"episode_{name}"]
            assert (math.isnan(got) and value is None) or got == value


@pytest.mark.parametrize("kwargs", CASES)
def test_torchrl_pettingzoo_wrapper_drives_the_env(kwargs: dict[str, Any]) -> None:
    env = PettingZooWrapper(multiseek.parallel_env(**SMALL, **kwargs), seed=0)
    groups = {"seeker": [f"seeker_{i}" for i in range(kwargs["n_seekers"])]}
    if kwargs.get("learned_target"):
        groups["target"] = ["target_0"]
    assert env.group_map == groups
    check_env_specs(env)
    td = env.rollout(2 * SMALL["max_steps"], break_when_any_done=False)
    error = td["next", "seeker", "info", "episode_tracking_error"][:, 0].numpy()
    ended = td["next", "seeker", "truncated"][:, 0, 0].numpy()
    assert ended.tolist() == ([False] * 5 + [True]) * 2
    assert np.all(np.isfinite(error[ended])) and np.all(np.isnan(error[~ended]))
