"""The vector envs (issue 7): SB3 VecEnv and Gymnasium VectorEnv over the batched core."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import multiseek
from multiseek.vector import SeekerVecEnv, SeekerVectorEnv

KEYS = ("entropy", "collision_penalty", "tracking_error", "estimate", "true_distance")


def _same_info(a: dict, b: dict) -> None:
    for key in KEYS:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert a["filter_reset"] == b["filter_reset"]
    if "measurement" in b:
        np.testing.assert_array_equal(a["measurement"], b["measurement"])


def _actions(mode: str, steps: int, k: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    if mode == "discrete":
        return rng.integers(0, 13, size=(steps, k))
    return rng.uniform(-1, 1, size=(steps, k, 2)).astype(np.float32)


@pytest.mark.parametrize("mode", ["discrete", "continuous"])
def test_sb3_vec_env_equals_single_envs_across_auto_resets(mode: str) -> None:
    k, seed, steps = 3, 10, 25  # max_steps 10: two auto-resets per sub-env
    venv = SeekerVecEnv(k, seed=seed, max_steps=10, action_mode=mode)
    singles = [multiseek.SeekerEnv(max_steps=10, action_mode=mode) for _ in range(k)]
    obs = venv.reset()
    for i, env in enumerate(singles):
        o, info = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs[i], o)
        _same_info(venv.reset_infos[i], info)
    for a in _actions(mode, steps, k):
        obs, rewards, dones, infos = venv.step(a)
        for i, env in enumerate(singles):
            o, r, term, trunc, info = env.step(a[i])
            assert rewards[i] == np.float32(r) and dones[i] == (term or trunc)
            _same_info(infos[i], info)
            if trunc:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["episode"]["tracking_error"] == info["episode_tracking_error"]
                assert infos[i]["episode"]["l"] == 10
                o, info = env.reset()
                _same_info(venv.reset_infos[i], info)
            np.testing.assert_array_equal(obs[i], o)


def test_sb3_checks_and_a_short_training_run() -> None:
    from stable_baselines3 import DQN
    from stable_baselines3.common.vec_env import VecCheckNan, VecMonitor

    venv = VecMonitor(VecCheckNan(SeekerVecEnv(4, seed=0, max_steps=20), raise_exception=True))
    obs = venv.reset()
    assert obs.shape == (4, *venv.observation_space.shape)
    rng = np.random.default_rng(0)
    for _ in range(45):
        obs, rewards, _, _ = venv.step(rng.integers(0, 13, size=4))
        assert venv.observation_space.contains(obs[0]) and np.all(np.isfinite(rewards))
    assert venv.get_attr("config")[0].max_steps == 20
    assert venv.env_is_wrapped(VecMonitor) == [False] * 4
    model = DQN("MlpPolicy", venv, learning_starts=50, buffer_size=1000, seed=0)
    model.learn(200)
    assert len(model.ep_info_buffer) > 0 and "r" in model.ep_info_buffer[0]


def test_sb3_seed_applies_at_next_reset() -> None:
    a, b = SeekerVecEnv(2), SeekerVecEnv(2)
    a.seed(3)
    b.seed(3)
    np.testing.assert_array_equal(a.reset(), b.reset())
    np.testing.assert_array_equal(a.simulator.state.targets, b.simulator.state.targets)


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_gymnasium_vector_env_equals_single_envs(mode: str) -> None:
    k, seed = 3, 20
    venv = SeekerVectorEnv(k, max_steps=8, autoreset_mode=mode)
    assert venv.metadata["autoreset_mode"] == AutoresetMode(
        "NextStep" if mode == "next_step" else "SameStep"
    )
    singles = [multiseek.SeekerEnv(max_steps=8) for _ in range(k)]
    obs, infos = venv.reset(seed=seed)
    assert venv.observation_space.contains(obs)
    expected = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(expected))
    pending = [False] * k
    for a in _actions("discrete", 20, k):
        obs, rewards, terms, truncs, infos = venv.step(a)
        assert venv.observation_space.contains(obs) and not terms.any()
        for i, env in enumerate(singles):
            if pending[i]:  # next_step: this call resets sub-env i and ignores its action
                o, _ = env.reset()
                r, trunc, pending[i] = 0.0, False, False
            else:
                o, r, _, trunc, info = env.step(int(a[i]))
                if not (trunc and mode == "same_step"):  # then infos hold the reset info
                    np.testing.assert_array_equal(infos["entropy"][i], info["entropy"])
                if trunc and mode == "same_step":
                    np.testing.assert_array_equal(infos["final_obs"][i], o)
                    fin = infos["final_info"]
                    assert fin["episode_tracking_error"][i] == info["episode_tracking_error"]
                    o, _ = env.reset()
                elif trunc:
                    pending[i] = True
            assert rewards[i] == r and truncs[i] == trunc
            np.testing.assert_array_equal(obs[i], o)


def test_gymnasium_vector_env_resets_each_sub_env_on_its_own_end() -> None:
    venv = SeekerVectorEnv(2, seed=1, max_steps=6, autoreset_mode="same_step")
    single = multiseek.SeekerEnv(max_steps=6)
    venv.reset()
    single.reset(seed=2)  # sub-env 1
    for _ in range(3):
        venv.step(np.array([12, 12]))
        single.step(12)
    obs, _ = venv.reset(options={"reset_mask": [False, True]})  # only sub-env 1 starts over
    o, _ = single.reset()
    np.testing.assert_array_equal(obs[1], o)
    ends = []
    for _ in range(9):
        obs, _, _, truncs, _ = venv.step(np.array([3, 3]))
        o, _, _, trunc, _ = single.step(3)
        assert truncs[1] == trunc
        if trunc:
            o, _ = single.reset()
        np.testing.assert_array_equal(obs[1], o)
        ends.append(truncs.tolist())
    assert ends[2] == [True, False] and ends[5] == [False, True] and ends[8] == [True, False]
    assert venv.simulator.state.step.tolist() == [0, 3]


def test_bad_actions_and_configs_are_rejected() -> None:
    venv = SeekerVectorEnv(2, seed=0)
    venv.reset()
    with pytest.raises(ValueError, match="actions"):
        venv.step(np.array([0, 13]))
    with pytest.raises(ValueError, match="actions"):
        venv.step(np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="learned_target"):
        SeekerVectorEnv(2, learned_target=True)
    with pytest.raises(ValueError, match="autoreset_mode"):
        SeekerVectorEnv(2, autoreset_mode="disabled")
    with pytest.raises(ValueError, match="n_particles"):
        SeekerVecEnv(2, n_particles=0)


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_gymnasium_vector_env_equals_gymnasiums_sync_vector_env(mode: str) -> None:
    """Gymnasium's own reference vector env (``SyncVectorEnv`` of single envs, the same
    autoreset mode) gives the same observations, rewards, ends and per-env infos, and the
    spaces are its batched spaces."""
    from gymnasium.utils.env_checker import data_equivalence
    from gymnasium.vector import SyncVectorEnv
    from gymnasium.vector.utils import batch_space

    k, seed = 3, 5
    venv = SeekerVectorEnv(k, max_steps=7, autoreset_mode=mode)
    reference = SyncVectorEnv(
        [lambda: multiseek.SeekerEnv(max_steps=7) for _ in range(k)],
        autoreset_mode=AutoresetMode("NextStep" if mode == "next_step" else "SameStep"),
    )
    assert venv.single_observation_space == reference.single_observation_space
    assert venv.observation_space == batch_space(venv.single_observation_space, k)
    assert venv.action_space == reference.action_space
    obs, infos = venv.reset(seed=seed)
    ref_obs, ref_infos = reference.reset(seed=seed)
    assert data_equivalence(obs, ref_obs, exact=True)
    np.testing.assert_array_equal(infos["entropy"], ref_infos["entropy"])
    for a in _actions("discrete", 18, k):
        got = venv.step(a)
        ref = reference.step(a)
        for x, y in zip(got[:4], ref[:4], strict=True):
            assert data_equivalence(x, y, exact=True)
        for key in ("entropy", "tracking_error"):
            mask = ref[4].get(f"_{key}", np.ones(k, dtype=bool))
            np.testing.assert_array_equal(got[4][key][mask], ref[4][key][mask])
    reference.close()
