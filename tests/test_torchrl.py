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

from tensordict import TensorDict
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


# ------------------------------------------------------------ the batched TorchRL env
def _torch_env(num_envs: int, **kwargs: Any) -> Any:
    from multiseek.integrations.torchrl import MultiSeekTorchEnv

    return MultiSeekTorchEnv(num_envs, **{**SMALL, **kwargs})


def test_batched_env_step_before_reset_is_a_value_error() -> None:
    env = _torch_env(2, seed=0, n_seekers=2)
    with pytest.raises(ValueError, match="before reset"):
        env.step(env.full_action_spec.rand())
    env.rand_step(env.reset())  # after a reset it steps


@pytest.mark.parametrize("kwargs", [*CASES, {"n_seekers": 1, "obs_mode": "rich"}])
def test_batched_env_passes_check_env_specs(kwargs: dict[str, Any]) -> None:
    env = _torch_env(3, seed=1, **kwargs)
    s = kwargs["n_seekers"]
    assert env.batch_size == (3,)
    assert env.observation_spec["seeker", "observation"].shape[:2] == (3, s)
    assert env.full_reward_spec["seeker", "reward"].shape == (3, s, 1)
    assert env.full_done_spec["seeker", "done"].shape == (3, s, 1)
    has_target = ("target", "action") in env.full_action_spec.keys(True)
    assert has_target == kwargs.get("learned_target", False)
    check_env_specs(env)


def test_batched_env_on_the_torch_belief_passes_check_env_specs() -> None:
    pytest.importorskip("torch")
    check_env_specs(_torch_env(2, seed=0, backend="torch"))


def _random_actions(env: Any, group: str, rng: np.random.Generator) -> Any:
    import torch

    spec = env.full_action_spec[group, "action"]
    if spec.dtype == torch.int64:
        return torch.as_tensor(rng.integers(0, 13, size=spec.shape))
    return torch.as_tensor(rng.uniform(-1, 1, size=spec.shape), dtype=torch.float32)


@pytest.mark.parametrize("kwargs", CASES)
def test_batched_env_equals_the_pettingzoo_env_per_sub_env(kwargs: dict[str, Any]) -> None:
    """Sub-env ``i`` seeded ``seed + i`` plays what ``parallel_env`` reset with ``seed + i``
    plays, across the automatic resets of ``step_and_maybe_reset`` (steps 6 and 12)."""
    k, seed, steps = 3, 10, 14
    env = _torch_env(k, seed=seed, **kwargs)
    singles = [multiseek.parallel_env(**SMALL, **kwargs) for _ in range(k)]
    groups = {"seeker": singles[0].seekers, "target": singles[0].targets}
    groups = {g: names for g, names in groups.items() if names}
    td = env.reset()
    expected = [single.reset(seed=seed + i)[0] for i, single in enumerate(singles)]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        for i, obs in enumerate(expected):
            for g, names in groups.items():
                for j, agent in enumerate(names):
                    np.testing.assert_array_equal(td[g, "observation"][i, j].numpy(), obs[agent])
        for g in groups:
            td[g, "action"] = _random_actions(env, g, rng)
        td, td_next = env.step_and_maybe_reset(td)
        for i, single in enumerate(singles):
            actions = {
                agent: td[g, "action"][i, j].numpy()
                for g, names in groups.items()
                for j, agent in enumerate(names)
            }
            if kwargs["action_mode"] == "discrete":
                actions = {a: int(v) if v.ndim == 0 else v for a, v in actions.items()}
            obs, rewards, _, truncs, infos = single.step(actions)
            for g, names in groups.items():
                nxt = td["next", g]
                for j, agent in enumerate(names):
                    np.testing.assert_array_equal(nxt["observation"][i, j].numpy(), obs[agent])
                    assert nxt["reward"][i, j, 0].item() == np.float32(rewards[agent])
                    assert nxt["truncated"][i, j, 0].item() is truncs[agent]
                    for key in ("entropy", "tracking_error", *EPISODE_KEYS):
                        np.testing.assert_array_equal(
                            nxt["info", key][i, j].numpy(), np.float32(infos[agent][key])
                        )
            assert td["next", "done"][i, 0].item() is all(truncs.values())
            if not single.agents:
                obs, _ = single.reset()
            expected[i] = obs
        td = td_next


def test_batched_env_ends_at_max_steps_and_resets_only_the_masked_sub_envs() -> None:
    import torch

    env = _torch_env(3, seed=4)
    td = env.rollout(100, break_when_any_done=True)
    assert td.shape == (3, SMALL["max_steps"])  # stops at the end, max_steps later
    done = td["next", "done"][..., 0]
    assert not done[:, :-1].any() and done[:, -1].all()
    assert not td["next", "terminated"].any()
    assert td["next", "seeker", "truncated"][:, -1].all()
    assert np.isfinite(td["next", "seeker", "info", "episode_tracking_error"][:, -1].numpy()).all()
    assert env.simulator.state.step.tolist() == [SMALL["max_steps"]] * 3
    before = env.simulator.state.targets.copy()
    mask = torch.tensor([[False], [True], [False]])
    out = env.reset(TensorDict({"_reset": mask}, batch_size=[3]))
    assert env.simulator.state.step.tolist() == [SMALL["max_steps"], 0, SMALL["max_steps"]]
    np.testing.assert_array_equal(env.simulator.state.targets[[0, 2]], before[[0, 2]])
    assert not out["done"].any()
    assert np.isnan(out["seeker", "info", "measurement"][1].numpy()).all()
    assert np.isnan(out["seeker", "info", "episode_tracking_error"][1].numpy()).all()


def test_batched_env_outputs_are_not_changed_by_later_steps_or_resets() -> None:
    """The tensors a step hands out are its own: the next step and a partial reset (which
    write into the simulator's arrays) leave them as they were."""
    import torch

    env = _torch_env(2, seed=3, learned_target=True)
    td = env.reset()
    for group in ("seeker", "target"):
        td[group, "action"] = torch.ones(
            env.full_action_spec[group, "action"].shape, dtype=torch.int64
        )
    out = env.step(td)["next"]
    kept = out.clone()
    td = out.clone()
    for group in ("seeker", "target"):
        td[group, "action"] = torch.zeros(
            env.full_action_spec[group, "action"].shape, dtype=torch.int64
        )
    env.step(td)
    env.reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2]))
    keys = list(kept.keys(True, True))
    assert ("seeker", "reward") in keys and ("seeker", "info", "measurement") in keys
    for key in keys:
        torch.testing.assert_close(out[key], kept[key], rtol=0, atol=0, equal_nan=True)


def test_batched_env_rejects_bad_input() -> None:
    import torch

    with pytest.raises(ValueError, match="num_envs"):
        _torch_env(0)
    env = _torch_env(2, seed=0)
    td = env.reset()
    td["seeker", "action"] = torch.tensor([[13], [0]])
    with pytest.raises(ValueError, match="discrete actions"):
        env.step(td)
    cont = _torch_env(2, seed=0, action_mode="continuous")
    td = cont.reset()
    td["seeker", "action"] = torch.tensor([[[0.0, 2.0]], [[0.0, 0.0]]])
    with pytest.raises(ValueError, match="continuous actions"):
        cont.step(td)
    # a wrong shape (a one-hot, a third velocity component) is named, not a broadcasting error
    td = env.reset()
    td["seeker", "action"] = torch.zeros((2, 1, 13), dtype=torch.int64)
    with pytest.raises(ValueError, match=r"\('seeker', 'action'\) must have shape \(2, 1\)"):
        env.step(td)
    td = cont.reset()
    td["seeker", "action"] = torch.zeros((2, 1, 3))
    with pytest.raises(ValueError, match=r"must have shape \(2, 1, 2\)"):
        cont.step(td)


def test_batched_env_reproduces_from_its_seed() -> None:
    import torch

    def fly_north(td: Any) -> Any:
        td["seeker", "action"] = torch.zeros((2, 1), dtype=torch.int64)
        return td

    a, b, c = _torch_env(2, seed=7), _torch_env(2), _torch_env(2, seed=8)
    b.set_seed(7)
    ra, rb, rc = (env.rollout(4, fly_north) for env in (a, b, c))
    key = ("next", "seeker", "observation")
    np.testing.assert_array_equal(ra[key].numpy(), rb[key].numpy())
    # sub-env 1 of seed 7 is sub-env 0 of seed 8
    np.testing.assert_array_equal(ra[key][1].numpy(), rc[key][0].numpy())


def test_a_collector_with_a_shared_mlp_actor_samples_whole_episodes() -> None:
    import torch
    from tensordict.nn import TensorDictModule
    from torchrl.collectors import Collector
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor

    env = _torch_env(4, seed=3, n_seekers=2)
    net = MultiAgentMLP(
        n_agent_inputs=env.observation_spec["seeker", "observation"].shape[-1],
        n_agent_outputs=13,
        n_agents=2,
        centralised=False,
        share_params=True,
        depth=1,
        num_cells=16,
    )
    actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=[("seeker", "observation")], out_keys=[("seeker", "logits")]),
        spec=env.full_action_spec,
        in_keys={"logits": ("seeker", "logits")},
        out_keys=[("seeker", "action")],
        distribution_class=torch.distributions.Categorical,
    )
    frames = 4 * 2 * SMALL["max_steps"]
    collector = Collector(
        env,
        actor,
        frames_per_batch=frames,
        total_frames=frames,
        auto_register_policy_transforms=False,
    )
    batch = next(iter(collector))
    collector.shutdown()
    assert batch.shape == (4, 2 * SMALL["max_steps"])
    done = batch["next", "done"][..., 0]
    assert done.sum().item() == 8 and done[:, SMALL["max_steps"] - 1 :: SMALL["max_steps"]].all()
    # the step after an end starts a new episode: no readings yet at its first observation
    first = batch["seeker", "info", "measurement"][:, :: SMALL["max_steps"]]
    assert torch.isnan(first).all()
    assert torch.isfinite(batch["seeker", "info", "measurement"][:, 1]).all()
