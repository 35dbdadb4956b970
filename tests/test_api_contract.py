"""The public contract at its edges: a refused call changes nothing, every bad input is a
ValueError that names it, and PettingZoo's seed and state checkers pass."""

from __future__ import annotations

import importlib
import math
from typing import Any

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

import multiseek
from multiseek.config import ScenarioConfig
from multiseek.vector import SeekerVectorEnv


def _same_obs(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


# ------------------------------------------------------------------ the AEC form
def test_aec_bad_action_raises_at_once_and_is_not_stored() -> None:
    aec, ref = multiseek.env(n_seekers=2), multiseek.env(n_seekers=2)
    aec.reset(seed=0)
    ref.reset(seed=0)
    with pytest.raises(ValueError, match=r"'seeker_0'.*99"):
        aec.step(99)
    assert aec.agent_selection == "seeker_0"  # still seeker_0's turn
    for env in (aec, ref):
        env.step(1)
        env.step(2)
    obs, ref_obs = aec.observe("seeker_0"), ref.observe("seeker_0")
    np.testing.assert_array_equal(obs, ref_obs)
    assert aec.agent_selection == "seeker_0"


# ------------------------------------------------------------------ refused resets
BAD_OPTIONS: list[Any] = [
    {"seekers": [[1, 2]]},  # wrong shape
    {"seekers": [["a", 1, 0]]},  # not numbers
    {"targets": [[100.0, 100.0, 5.0, 0.0]]},  # faster than target_speed
    [1, 2],  # not a dict
]


@pytest.mark.parametrize("options", BAD_OPTIONS)
def test_refused_reset_reseeds_nothing(options: Any) -> None:
    env, ref = multiseek.parallel_env(), multiseek.parallel_env()
    env.reset(seed=1)
    ref.reset(seed=1)
    with pytest.raises(ValueError, match=r"reset option|options"):
        env.reset(seed=9, options=options)
    _same_obs(env.reset()[0], ref.reset()[0])  # both continue seed 1's generator


@pytest.mark.parametrize("seed", [-1, "x", 1.5, True])
def test_bad_seed_is_a_value_error(seed: Any) -> None:
    with pytest.raises(ValueError, match="seed"):
        multiseek.parallel_env().reset(seed=seed)
    with pytest.raises(ValueError, match="seed"):
        multiseek.SeekerEnv().reset(seed=seed)
    with pytest.raises(ValueError, match="seed"):
        SeekerVectorEnv(2).reset(seed=[0, seed])


def test_wrappers_refused_reset_reseeds_nothing() -> None:
    env, ref = multiseek.SeekerEnv(), multiseek.SeekerEnv()
    env.reset(seed=1)
    ref.reset(seed=1)
    with pytest.raises(ValueError, match="reset option 'seekers'"):
        env.reset(seed=9, options={"seekers": [[1, 2]]})
    np.testing.assert_array_equal(env.reset()[0], ref.reset()[0])
    venv, vref = SeekerVectorEnv(2, seed=1), SeekerVectorEnv(2, seed=1)
    venv.reset()
    vref.reset()
    with pytest.raises(ValueError, match="reset option 'seekers'"):
        venv.reset(seed=9, options={"seekers": [[1, 2]]})
    np.testing.assert_array_equal(venv.reset()[0], vref.reset()[0])


def test_reset_options_leave_the_callers_arrays_alone() -> None:
    seekers = np.array([[50.0, 60.0, 7.0]])  # heading over 2 pi: the env wraps its own copy
    env = multiseek.parallel_env()
    env.reset(seed=0, options={"seekers": seekers})
    assert seekers[0, 2] == 7.0
    assert env.simulator.state.seekers[0, 0, 2] == pytest.approx(7.0 - 2 * math.pi)


# ------------------------------------------------------------------ the vector env
def test_reset_mask_must_be_num_envs_booleans() -> None:
    venv = SeekerVectorEnv(3, seed=0)
    venv.reset()
    for mask in ([True], np.array([1, 0, 1]), np.zeros(3, bool)):
        with pytest.raises(ValueError, match="reset_mask"):
            venv.reset(options={"reset_mask": mask})
    venv.reset(options={"reset_mask": np.array([True, False, False])})


def test_bad_actions_at_a_pending_autoreset_are_value_errors_and_change_nothing() -> None:
    venv, ref = SeekerVectorEnv(3, seed=1, max_steps=4), SeekerVectorEnv(3, seed=1, max_steps=4)
    for v in (venv, ref):
        v.reset()
        for _ in range(4):
            v.step(np.zeros(3, int))
    for bad in (np.array([0, 1]), None, np.full(3, "1")):
        with pytest.raises(ValueError, match="actions"):
            venv.step(bad)
    obs, *_ = venv.step(np.ones(3, int))
    ref_obs, *_ = ref.step(np.ones(3, int))
    np.testing.assert_array_equal(obs, ref_obs)
    cont = SeekerVectorEnv(2, seed=0, action_mode="continuous")
    cont.reset()
    with pytest.raises(ValueError, match="actions must be numbers"):
        cont.step(np.full((2, 2), "0.1"))


# ------------------------------------------------------------------ actions
@pytest.mark.parametrize("action", [[3], np.array([[3]]), np.array([3]), 3.0, "3", True])
def test_discrete_actions_are_what_discrete_contains(action: Any) -> None:
    env = multiseek.parallel_env()
    env.reset(seed=0)
    if action is not True:  # Discrete takes a bool as an int; a bool is no heading here
        assert not env.action_space("seeker_0").contains(action)
    with pytest.raises(ValueError, match="'seeker_0'"):
        env.step({"seeker_0": action})
    env.step({"seeker_0": np.int64(3)})  # numpy's integers and 0-d arrays are actions
    env.step({"seeker_0": np.array(3)})


@pytest.mark.parametrize("action", [["0.5", "0.5"], [True, False], np.array([None, None])])
def test_continuous_actions_must_be_numbers(action: Any) -> None:
    env = multiseek.parallel_env(action_mode="continuous")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action of 'seeker_0' must be 2 numbers"):
        env.step({"seeker_0": action})


# ------------------------------------------------------------------ the Gymnasium faces
def test_single_agent_step_before_reset_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="before reset"):
        multiseek.SeekerEnv(n_seekers=2).step(0)
    with pytest.raises(ValueError, match="before reset"):
        multiseek.TargetEnv().step(0)


def test_batched_faces_step_before_reset_is_a_value_error() -> None:
    from multiseek.rng import spawn
    from multiseek.sim import Simulator
    from multiseek.vector import SeekerVecEnv

    sim = Simulator(ScenarioConfig(n_particles=50), 3)
    u = np.zeros((3, 1, 2))
    with pytest.raises(ValueError, match=r"before reset\(\): environments \[0, 1, 2\]"):
        sim.step(u)
    sim.reset(spawn(0, 2), env_ids=[0, 2])
    with pytest.raises(ValueError, match=r"environments \[1\] never reset"):
        sim.step(u)
    assert sim.state.step.tolist() == [0, 0, 0]  # refused: nothing moved
    sim.reset(spawn(1, 1), env_ids=[1])
    sim.step(u)
    assert sim.state.step.tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match="before reset"):
        SeekerVecEnv(2, max_steps=4, n_particles=50).step(np.array([0, 0]))
    with pytest.raises(ValueError, match="before reset"):
        SeekerVectorEnv(2, max_steps=4, n_particles=50).step(np.array([0, 0]))


@pytest.mark.parametrize("num_envs", [2.5, True, "2", 0, -1, None])
def test_num_envs_must_be_a_positive_integer(num_envs: Any) -> None:
    from multiseek.vector import SeekerVecEnv

    for face in (SeekerVectorEnv, SeekerVecEnv):
        with pytest.raises(
            ValueError, match=f"num_envs must be a positive integer, got {num_envs!r}"
        ):
            face(num_envs, max_steps=4, n_particles=50)


def test_state_before_reset_is_a_value_error() -> None:
    env = multiseek.parallel_env(max_steps=3)
    with pytest.raises(ValueError, match=r"state\(\) called before reset"):
        env.state()
    env.reset(seed=0)
    assert env.state().shape == env.state_space.shape


class _DrawingTeammate:
    """A teammate that draws from its own generator on every call."""

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray, view: Any) -> int:
        return int(self.rng.integers(0, 13))


def test_refused_seeker_step_does_not_advance_the_embedded_policies() -> None:
    envs = [multiseek.SeekerEnv(n_seekers=2, teammate_policy=_DrawingTeammate()) for _ in "ab"]
    for env in envs:
        env.reset(seed=1)
    with pytest.raises(ValueError, match="'seeker_0'"):
        envs[0].step(99)
    for _ in range(5):
        a, b = (env.step(4)[0] for env in envs)
        np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------ spaces and state
def test_spaces_per_agent_unknown_agents_and_render_before_reset() -> None:
    env = multiseek.parallel_env(n_seekers=2, render_mode="rgb_array")
    assert env.observation_space("seeker_0") is env.observation_space("seeker_0")  # cached
    assert env.observation_space("seeker_0") is not env.observation_space("seeker_1")
    with pytest.raises(ValueError, match="unknown agent 'seeker_7'"):
        env.observation_space("seeker_7")
    with pytest.raises(ValueError, match="unknown agent 'seeker_7'"):
        env.action_space("seeker_7")
    with pytest.raises(ValueError, match=r"render.*before reset"):
        env.render()


@pytest.mark.parametrize(
    "kwargs", [{}, {"n_seekers": 2, "learned_target": True, "target_motion": "constant_velocity"}]
)
def test_pettingzoo_state_test(kwargs: dict[str, Any]) -> None:
    from pettingzoo.test import state_test

    state_test(multiseek.env(**kwargs), multiseek.parallel_env(**kwargs))
    env = multiseek.parallel_env(**kwargs)
    env.reset(seed=3)
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
        assert env.state_space.contains(env.state())


def _nan_aware(a: Any, b: Any, exact: bool = False) -> bool:
    """Gymnasium's ``data_equivalence``, exact, with NaN equal to NaN (a reading not yet taken
    is NaN in the infos, SPEC 5, and NaN != NaN)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype.kind == "f":
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_nan_aware(a[k], b[k]) for k in a)
    return bool(data_equivalence(a, b, exact=True))


@pytest.mark.parametrize("kwargs", [{}, {"n_seekers": 2, "learned_target": True}])
def test_pettingzoo_seed_tests_with_nan_equal_to_nan(
    kwargs: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    # the module, which pettingzoo.test shadows with its function of the same name
    seed_test_module = importlib.import_module("pettingzoo.test.seed_test")

    # without the patch the checker fails on the infos' NaN readings alone
    with pytest.raises(AssertionError, match="infos"):
        seed_test_module.parallel_seed_test(lambda: multiseek.parallel_env(**kwargs), 50)
    monkeypatch.setattr(seed_test_module, "data_equivalence", _nan_aware)
    seed_test_module.parallel_seed_test(lambda: multiseek.parallel_env(**kwargs), 100)
    seed_test_module.seed_test(lambda: multiseek.env(**kwargs), 100)


# ------------------------------------------------------------------ config
def test_numpy_numbers_are_config_values() -> None:
    c = ScenarioConfig(n_seekers=np.int64(2), seeker_speed=np.float32(5.0), dt=np.float64(1))
    assert type(c.n_seekers) is int and c.n_seekers == 2
    assert type(c.seeker_speed) is float and c.seeker_speed == 5.0
    assert type(c.dt) is float
    with pytest.raises(ValueError, match="n_seekers must be an integer"):
        ScenarioConfig(n_seekers=np.float64(2.0))
    with pytest.raises(ValueError, match="entropy_bins must be at least 2, got 1"):
        ScenarioConfig(entropy_bins=1)
