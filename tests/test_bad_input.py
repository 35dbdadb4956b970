"""Bad input is a ValueError that names the field, argument or agent and the value, and leaves
the state unchanged; config fields are checked at construction."""

from __future__ import annotations

import copy
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import multiseek
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
from multiseek.vector import SeekerVectorEnv

SMALL = {"n_particles": 50}


def _sim_snapshot(sim: Simulator) -> dict[str, Any]:
    """The state a refused call must leave as it was: world, belief, generators, step."""
    return {
        "seekers": sim.state.seekers.copy(),
        "targets": sim.state.targets.copy(),
        "waypoints": copy.deepcopy(sim.state.waypoints),
        "step": sim.state.step.copy(),
        "particles": np.array(sim.belief.particles, copy=True),
        "rngs": [copy.deepcopy(r.bit_generator.state) for r in sim.rngs],
        "belief_rngs": [copy.deepcopy(r.bit_generator.state) for r in sim.belief_rngs],
        "rng_ids": [id(r) for r in sim.rngs],
        "belief_seeds": sim.belief_seeds.copy(),
    }


def _assert_same(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            assert repr(a[key]) == repr(b[key]), key


def _reset_sim(b: int = 2, **kwargs: Any) -> Simulator:
    sim = Simulator(ScenarioConfig(**{**SMALL, **kwargs}), b)
    sim.reset([np.random.default_rng(i) for i in range(b)])
    return sim


# ------------------------------------------------------------------ A: Simulator.step
BAD_SEEKER_U: list[tuple[Any, str]] = [
    (np.zeros((1, 2, 2)), r"seeker_u must have shape \(B, S, 2\) = \(2, 2, 2\).*\(1, 2, 2\)"),
    (np.zeros((2, 3, 2)), r"seeker_u must have shape \(B, S, 2\) = \(2, 2, 2\).*\(2, 3, 2\)"),
    (np.zeros((2, 2, 3)), r"seeker_u must have shape .*got shape \(2, 2, 3\)"),
    (np.zeros((2, 1, 2)), r"seeker_u must have shape .*got shape \(2, 1, 2\)"),
    (np.full((2, 2, 2), np.nan), r"seeker_u must be finite, got array\(\[\[\[nan"),
    (np.full((2, 2, 2), "x"), r"seeker_u must be finite numbers, got dtype <U1"),
    (0.5, r"seeker_u must have shape .*got shape \(\): 0.5"),
    ([[[0, 0], [0]], [[0, 0], [0, 0]]], r"seeker_u must be finite numbers of shape"),
    (np.ones((2, 2, 2), dtype=bool), r"seeker_u must be finite numbers, got dtype bool"),
]


@pytest.mark.parametrize(("u", "message"), BAD_SEEKER_U)
def test_simulator_step_refuses_bad_seeker_velocities(u: Any, message: str) -> None:
    sim = _reset_sim(2, n_seekers=2)
    before = _sim_snapshot(sim)
    with pytest.raises(ValueError, match=message):
        sim.step(u)
    _assert_same(before, _sim_snapshot(sim))
    sim.step(np.zeros((2, 2, 2)))  # still steps
    assert sim.state.step.tolist() == [1, 1]


@pytest.mark.parametrize(
    ("u", "message"),
    [
        (np.full((2, 1, 2), np.nan), r"target_u must be finite"),
        (np.zeros((2, 2, 2)), r"target_u must have shape \(B, T, 2\) = \(2, 1, 2\)"),
        (np.full((2, 1, 2), "x"), r"target_u must be finite numbers, got dtype"),
        (3.0, r"target_u must have shape \(B, T, 2\)"),
    ],
)
def test_simulator_step_refuses_bad_target_velocities(u: Any, message: str) -> None:
    sim = _reset_sim(2, learned_target=True)
    before = _sim_snapshot(sim)
    with pytest.raises(ValueError, match=message):
        sim.step(np.zeros((2, 1, 2)), u)
    _assert_same(before, _sim_snapshot(sim))


def test_simulator_step_of_checked_velocities_equals_the_unchecked_step() -> None:
    a, b = _reset_sim(2, n_seekers=2), _reset_sim(2, n_seekers=2)
    u = np.random.default_rng(0).uniform(-1, 1, (5, 2, 2, 2))
    for k in range(5):
        ra, rb = a.step(u[k]), b.step_unchecked(u[k])
        np.testing.assert_array_equal(ra.seeker_rewards, rb.seeker_rewards)
    np.testing.assert_array_equal(a.state.seekers, b.state.seekers)
    np.testing.assert_array_equal(a.belief.estimate(), b.belief.estimate())


# ------------------------------------------------------------------ B: Simulator.reset
@pytest.mark.parametrize(
    ("env_ids", "message"),
    [
        ([0, 5], r"env_ids must be distinct integers in \[0, 2\).*got \[0, 5\] \(entry 5\)"),
        ([-1], r"env_ids must be distinct integers in \[0, 2\).*\(entry -1\)"),
        ([True], r"env_ids must be .*\(entry True\)"),
        ([0, 0], r"env_ids must be distinct.*got \[0, 0\] \(an environment named twice\)"),
        ([0.0], r"env_ids must be .*\(entry 0.0\)"),
        (1, r"env_ids must be .*got 1"),
        ("0", r"env_ids must be .*got '0'"),
    ],
)
def test_simulator_reset_refuses_bad_env_ids(env_ids: Any, message: str) -> None:
    sim = _reset_sim(2)
    sim.step(np.zeros((2, 1, 2)))
    before = _sim_snapshot(sim)
    n = len(env_ids) if isinstance(env_ids, list) else 1
    with pytest.raises(ValueError, match=message):
        sim.reset([np.random.default_rng(9) for _ in range(n)], env_ids=env_ids)
    _assert_same(before, _sim_snapshot(sim))


@pytest.mark.parametrize(
    ("rngs", "message"),
    [
        ([np.random.default_rng(0), 5], r"rngs\[1\] must be a numpy.random.Generator, got 5"),
        ([np.random.default_rng(0)], r"rngs must be 2 generators.*got 1"),
        (np.random.default_rng(0), r"rngs must be a sequence of 2 numpy.random.Generator"),
        (None, r"rngs must be a sequence of 2 numpy.random.Generator, got None"),
        ([np.random.RandomState(0)] * 2, r"rngs\[0\] must be a numpy.random.Generator"),
    ],
)
def test_simulator_reset_refuses_bad_generators(rngs: Any, message: str) -> None:
    sim = _reset_sim(2)
    sim.step(np.zeros((2, 1, 2)))
    before = _sim_snapshot(sim)
    with pytest.raises(ValueError, match=message):
        sim.reset(rngs)
    _assert_same(before, _sim_snapshot(sim))


def test_simulator_reset_takes_numpy_integer_env_ids() -> None:
    a, b = _reset_sim(3), _reset_sim(3)
    a.reset([np.random.default_rng(7)], env_ids=np.array([2]))
    b.reset([np.random.default_rng(7)], env_ids=[2])
    np.testing.assert_array_equal(a.state.targets, b.state.targets)


# ------------------------------------------------------------------ C: TorchRL set_seed
@pytest.mark.parametrize("seed", [-1, 1.5, "x", True])
def test_torchrl_set_seed_refuses_bad_seeds_and_keeps_resetting(seed: Any) -> None:
    pytest.importorskip("torchrl")
    from multiseek.integrations.torchrl import MultiSeekTorchEnv

    env = MultiSeekTorchEnv(2, max_steps=3, **SMALL)
    ref = MultiSeekTorchEnv(2, max_steps=3, **SMALL)
    env.set_seed(4)
    ref.set_seed(4)
    with pytest.raises(
        ValueError, match=f"seed must be None or a non-negative integer, got {seed!r}"
    ):
        env.set_seed(seed)
    out, expected = env.reset(), ref.reset()  # the pending seeds of set_seed(4) still hold
    np.testing.assert_array_equal(
        out["seeker", "observation"].numpy(), expected["seeker", "observation"].numpy()
    )
    with pytest.raises(ValueError, match="seed must be None or a non-negative integer"):
        MultiSeekTorchEnv(2, seed=-1, **SMALL)


# ------------------------------------------------------------------ J: the Gymnasium faces
@pytest.mark.parametrize(
    ("face", "kwargs", "name"),
    [
        (multiseek.SeekerEnv, {"target_policy": 5}, "target_policy"),
        (multiseek.SeekerEnv, {"teammate_policy": "x", "n_seekers": 2}, "teammate_policy"),
        (multiseek.TargetEnv, {"seeker_policy": 5}, "seeker_policy"),
        (multiseek.TargetEnv, {"other_target_policy": 5, "n_targets": 2}, "other_target_policy"),
    ],
)
def test_single_agent_faces_refuse_policies_that_are_not_callables(
    face: Any, kwargs: dict[str, Any], name: str
) -> None:
    value = next(v for k, v in kwargs.items() if k.endswith("policy"))
    with pytest.raises(ValueError, match=f"{name} must be None or a callable .*got {value!r}"):
        face(**kwargs, **SMALL)


@pytest.mark.parametrize("seed", [-1, "x", 1.5, True])
def test_vector_faces_check_the_seed_at_construction(seed: Any) -> None:
    from multiseek.vector import SeekerVecEnv

    for face in (SeekerVectorEnv, SeekerVecEnv):
        with pytest.raises(
            ValueError, match=f"seed must be None or a non-negative integer, got {seed!r}"
        ):
            face(2, seed=seed, **SMALL)
    venv, ref = SeekerVecEnv(2, seed=3, **SMALL), SeekerVecEnv(2, seed=3, **SMALL)
    with pytest.raises(ValueError, match="seed must be None or a non-negative integer"):
        venv.seed(seed)  # SB3's seed(): refused before the seeds are stored
    np.testing.assert_array_equal(venv.reset(), ref.reset())


# ------------------------------------------------------------------ L: unknown reset options
def test_unknown_reset_options_are_ignored_with_a_warning() -> None:
    """A key no face reads is ignored, as Gymnasium's and PettingZoo's envs do (PettingZoo's
    api_test passes one), but a UserWarning names it and the known keys: the reset is the
    one without it."""
    message = r"option\(s\) 'seekerz' ignored; the known options are 'seekers', 'targets'"
    env, ref = multiseek.parallel_env(**SMALL), multiseek.parallel_env(**SMALL)
    with pytest.warns(UserWarning, match=message):
        obs, _ = env.reset(seed=9, options={"seekerz": [[1.0, 2.0, 0.0]]})
    np.testing.assert_array_equal(obs["seeker_0"], ref.reset(seed=9)[0]["seeker_0"])
    single, single_ref = multiseek.SeekerEnv(**SMALL), multiseek.SeekerEnv(**SMALL)
    with pytest.warns(UserWarning, match=message):
        first, _ = single.reset(seed=9, options={"seekerz": None})
    np.testing.assert_array_equal(first, single_ref.reset(seed=9)[0])
    sim = _reset_sim(2)
    with pytest.warns(UserWarning, match=message):
        sim.reset([np.random.default_rng(0), np.random.default_rng(1)], {"seekerz": None})
    venv = SeekerVectorEnv(2, seed=0, **SMALL)
    with pytest.warns(UserWarning, match="'seekers', 'targets', 'reset_mask'"):
        venv.reset(options={"mask": np.array([True, False])})


def test_the_reset_options_the_libraries_pass_still_work() -> None:
    from multiseek.vector import SeekerVecEnv

    env = multiseek.parallel_env(**SMALL)
    with pytest.warns(UserWarning, match="'options' ignored"):
        env.reset(seed=0, options={"options": 1})  # PettingZoo's api_test probe
    env.reset(seed=0, options={})
    env.reset(seed=0, options=None)
    multiseek.SeekerEnv(**SMALL).reset(seed=0, options={})  # Gymnasium's env_checker
    venv = SeekerVectorEnv(2, seed=0, **SMALL)
    venv.reset(options={})
    venv.reset(options={"reset_mask": np.array([True, False])})
    sb3 = SeekerVecEnv(2, seed=0, **SMALL)
    sb3.reset()
    sb3.set_options({})
    sb3.reset()
    sb3.set_options({"seekerz": 1})
    with pytest.warns(UserWarning, match=r"unknown reset option\(s\) 'seekerz' ignored"):
        sb3.reset()


# ------------------------------------------------------------------ I: baselines.make
@pytest.mark.parametrize("seed", [-1, "x", 1.5, True])
def test_make_checks_the_seed(seed: Any) -> None:
    from baselines.base import make

    with pytest.raises(
        ValueError, match=f"seed must be None or a non-negative integer, got {seed!r}"
    ):
        make("random", ScenarioConfig(**SMALL), seed=seed)
    controller = make("random", ScenarioConfig(**SMALL), seed=3)
    with pytest.raises(ValueError, match="seed must be None or a non-negative integer"):
        controller.reset(seed)


@pytest.mark.parametrize("config", [{"n_seekers": 1}, None, "default"])
def test_make_needs_a_scenario_config(config: Any) -> None:
    from baselines.base import make

    for name in ("circle", "hover", "hover+shield"):
        with pytest.raises(ValueError, match=f"config must be a ScenarioConfig, got {config!r}"):
            make(name, config)


@pytest.mark.parametrize(
    ("name", "settings", "message"),
    [
        ("mpc", {"max_standoff": "x"}, "mpc max_standoff must be a number, got 'x'"),
        ("mpc", {"max_standoff": None}, "mpc max_standoff must be a number, got None"),
        ("dqn", {"path": 5}, r"dqn path must be a file path \(a str or Path, or None\), got 5"),
        ("td3", {"train_config": 5}, "td3 train_config must be a ScenarioConfig or None, got 5"),
        ("ddpg", {"path": 5}, "ddpg path must be a file path"),
        ("mappo", {"path": 5}, r"mappo path must be a file path \(a str or Path\), got 5"),
        ("rllib", {"path": 5}, r"rllib path must be a file path \(a str or Path\), got 5"),
    ],
)
def test_make_checks_the_controllers_settings(
    name: str, settings: dict[str, Any], message: str
) -> None:
    from baselines.base import is_known, make

    if not is_known(name):
        pytest.skip(f"{name} is not installed here")
    config = ScenarioConfig(n_seekers=2) if name == "mappo" else ScenarioConfig()
    try:
        with pytest.raises(ValueError, match=message):
            make(name, config, **settings)
    except ModuleNotFoundError as err:  # casadi, torch or SB3 missing
        pytest.skip(str(err))


# ------------------------------------------------------------------ D: TeamConfig
@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("entropy_coeff", float("nan"), "TeamConfig.entropy_coeff must be finite, got nan"),
        ("entropy_coeff", -0.1, "TeamConfig.entropy_coeff must be non-negative, got -0.1"),
        ("max_grad_norm", -1.0, "TeamConfig.max_grad_norm must be positive, got -1.0"),
        ("max_grad_norm", float("nan"), "TeamConfig.max_grad_norm must be finite, got nan"),
        ("seed", "x", "TeamConfig.seed must be an integer, got 'x'"),
        ("seed", -1, "TeamConfig.seed must be non-negative, got -1"),
        ("eval_seed", -5, "TeamConfig.eval_seed must be non-negative, got -5"),
        ("max_collision", float("nan"), "TeamConfig.max_collision must be finite, got nan"),
        ("max_collision", -3.0, r"TeamConfig.max_collision must lie in \[0.0, 1.0\], got -3.0"),
    ],
)
def test_team_config_fields_have_rules(field: str, value: Any, message: str) -> None:
    pytest.importorskip("torchrl")
    from multiseek.integrations.torchrl_mappo import TeamConfig

    with pytest.raises(ValueError, match=f"^{message}$"):
        TeamConfig(**{field: value})
    TeamConfig(entropy_coeff=0.0, max_collision=1.0, seed=np.int64(3))  # the bounds pass


def test_train_team_refuses_a_nan_entropy_coefficient_in_one_line(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("torchrl")
    from multiseek.cli import main

    out = str(tmp_path / "team.pt")
    assert main(["train-team", "--entropy-coeff", "nan", "--out", out, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err == "multiseek train-team: error: TeamConfig.entropy_coeff must be finite, got nan\n"
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ E: the resamplers
RESAMPLER_NAMES = ["stratified", "systematic", "multinomial", "residual"]
BAD_WEIGHTS: list[tuple[Any, str]] = [
    (np.array([[0.5, np.nan, 0.5]]), r"weights must be finite, got array\(\[\[0.5, nan, 0.5\]\]\)"),
    (np.array([[0.5, np.inf, 0.5]]), "weights must be finite"),
    (np.zeros((1, 3)), "weights must have a positive total in every row"),
    (np.array([[0.5, -0.2, 0.7]]), "weights must be non-negative, got"),
    (np.zeros((1, 0)), r"weights must have shape \(..., N\) with N >= 1, got shape \(1, 0\)"),
    (np.array(1.0), r"weights must have shape \(..., N\) with N >= 1, got shape \(\)"),
    (np.array([["a", "b"]]), "weights must be numbers, got dtype <U1"),
]


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
@pytest.mark.parametrize(("weights", "message"), BAD_WEIGHTS)
def test_resamplers_refuse_bad_weights(name: str, weights: Any, message: str) -> None:
    from multiseek.belief import resampling

    rng = np.random.default_rng(0)
    state = copy.deepcopy(rng.bit_generator.state)
    with pytest.raises(ValueError, match=message):
        getattr(resampling, name)(weights, rng)
    assert rng.bit_generator.state == state  # nothing drawn


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
@pytest.mark.parametrize(
    ("rng", "message"),
    [
        (5, "rng must be a sequence of 2 numpy.random.Generator, got 5"),
        ("x", "rng must be a sequence of 2 numpy.random.Generator, got 'x'"),
        ([np.random.default_rng(0)] * 3, r"rng must be 2 generators, got 3"),
    ],
)
def test_resamplers_refuse_bad_generators(name: str, rng: Any, message: str) -> None:
    from multiseek.belief import resampling

    with pytest.raises(ValueError, match=message):
        getattr(resampling, name)(np.full((2, 4), 0.25), rng)


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
def test_resamplers_take_lists_and_unnormalised_weights(name: str) -> None:
    """A list is an array; unnormalised rows give the indices of the normalised ones; the
    checked functions give what the filter's unchecked ones give."""
    from multiseek.belief import resampling

    fn = getattr(resampling, name)
    w = np.random.default_rng(3).random((3, 40)) ** 2
    w /= w.sum(axis=1, keepdims=True)
    expected = resampling.RESAMPLERS[name](w, np.random.default_rng(5))
    np.testing.assert_array_equal(fn(w, np.random.default_rng(5)), expected)
    np.testing.assert_array_equal(fn(w.tolist(), np.random.default_rng(5)), expected)
    scaled = fn(w * 8.0, np.random.default_rng(5))  # exact in binary: the same cumulative sums
    np.testing.assert_array_equal(scaled, expected)
    assert fn([[3.0, 1.0]], np.random.default_rng(0)).shape == (1, 2)


# ------------------------------------------------------------------ F: grid.entropy
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bins": 0}, "bins must be a positive integer, got 0"),
        ({"bins": 2.5}, "bins must be a positive integer, got 2.5"),
        ({"bins": True}, "bins must be a positive integer, got True"),
        ({"area": 0.0}, "area must be a positive finite number of metres, got 0.0"),
        ({"area": float("nan")}, "area must be a positive finite number of metres, got nan"),
        ({"area": "200"}, "area must be a positive finite number of metres, got '200'"),
        ({"positions": np.full((1, 3, 2), np.nan)}, r"positions must be finite, got array"),
        ({"positions": np.zeros((3,))}, r"positions must have shape \(..., N, 2\), got shape"),
        ({"weights": np.array([[0.5, -0.5, 1.0]])}, "weights must be finite and non-negative"),
        ({"weights": np.array([[0.5, np.nan, 1.0]])}, "weights must be finite and non-negative"),
        ({"weights": np.ones((1, 4))}, r"weights must have shape \(1, 3\) \(one per position\)"),
    ],
)
def test_grid_entropy_refuses_bad_arguments(kwargs: dict[str, Any], message: str) -> None:
    from multiseek.belief import grid

    args: dict[str, Any] = {
        "positions": np.array([[[10.0, 10.0], [50.0, 60.0], [190.0, 5.0]]]),
        "weights": None,
        "area": 200.0,
        "bins": 10,
    }
    with pytest.raises(ValueError, match=message):
        grid.entropy(**{**args, **kwargs})
    grid.entropy(**args)  # the good arguments pass


def test_grid_entropy_checked_equals_unchecked() -> None:
    from multiseek.belief import grid

    rng = np.random.default_rng(0)
    p = rng.uniform(0, 200, (2, 3, 500, 2)).astype(np.float32)
    w = rng.random((2, 3, 500))
    for weights in (None, w):
        np.testing.assert_array_equal(
            grid.entropy(p, weights, 200.0, 50), grid.entropy_unchecked(p, weights, 200.0, 50)
        )


# ------------------------------------------------------------------ K, M: the standalone filter
def test_particle_filter_update_names_a_bad_sensor_and_bool_readings() -> None:
    from multiseek.belief.filters import ParticleFilter

    pf, ref = ParticleFilter(n_particles=200, seed=1), ParticleFilter(n_particles=200, seed=1)
    poses = np.array([[100.0, 100.0, 0.0]])
    with pytest.raises(ValueError, match=r"sensor must be None .*got 'fov'"):
        pf.update([0.3], poses, sensor="fov")  # type: ignore[arg-type]
    with pytest.raises(
        ValueError, match=r"z must be readings \(numbers, not bools\), got \[True\]"
    ):
        pf.update([True], poses)
    with pytest.raises(ValueError, match="dt must be a non-negative number of seconds, got '1'"):
        pf.predict("1")  # type: ignore[arg-type]
    pf.predict()
    ref.predict()
    pf.update([0.3], poses)
    ref.update([0.3], poses)
    np.testing.assert_array_equal(pf.particles, ref.particles)  # the refusals changed nothing


# ------------------------------------------------------------------ G, H: ScenarioConfig
@pytest.mark.parametrize("field", ["area_size", "target_speed", "prior_velocity", "position_noise"])
def test_config_numbers_past_float32_are_refused(field: str) -> None:
    with pytest.raises(
        ValueError, match=f"^ScenarioConfig.{field} must be at most 1e\\+12, got 1e\\+300$"
    ):
        ScenarioConfig(**{field: 1e300})
    ScenarioConfig(**{field: 1e12})  # the largest value passes


def test_config_max_steps_is_bounded_by_the_memory_guard() -> None:
    """An integer size is not capped by number; the memory guard refuses what its per-step
    records would need, naming the field."""
    with pytest.raises(
        ValueError, match=f"per-step records of max_steps={2**70} .*lower max_steps"
    ):
        ScenarioConfig(max_steps=2**70)


def test_the_memory_guard_counts_the_entropy_grid_and_the_records(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import multiseek.config
    from multiseek.config import grid_bytes, record_bytes

    monkeypatch.setattr(multiseek.config, "available_memory_bytes", lambda: 16 * 2**30)
    with pytest.raises(ValueError) as info:
        ScenarioConfig(entropy_bins=10**6)
    message = str(info.value)
    grid = grid_bytes(ScenarioConfig(), 1) * (10**6 // 50) ** 2
    assert f"entropy_bins=1000000 ({grid} bytes)" in message and "lower entropy_bins" in message
    with pytest.raises(ValueError) as info:
        ScenarioConfig(max_steps=10**10)
    records = record_bytes(ScenarioConfig(), 1) * 10**8  # 100 steps by default
    assert f"max_steps=10000000000 ({records} bytes)" in str(info.value)
    assert "lower max_steps" in str(info.value)
    with pytest.raises(ValueError, match=r"entropy_bins=4000 .*batch_size=64.*or the batch size"):
        Simulator(ScenarioConfig(entropy_bins=4000, n_particles=50), 64)


def test_numpy_bools_and_strings_are_config_values() -> None:
    c = ScenarioConfig(
        learned_target=np.bool_(True),
        target_motion=np.str_("flee"),
        target_motions=[np.str_("patrol"), "flee"],
        device=np.str_("cpu"),
    )
    assert c.learned_target is True and type(c.target_motion) is str
    assert all(type(m) is str for m in c.target_motions) and type(c.device) is str
    assert c == ScenarioConfig(
        learned_target=True, target_motion="flee", target_motions=("patrol", "flee")
    )
    with pytest.raises(ValueError, match="learned_target must be a bool, got 1"):
        ScenarioConfig(learned_target=1)  # type: ignore[arg-type]


def test_patrol_margin_message_shows_both_values() -> None:
    with pytest.raises(
        ValueError,
        match=r"^ScenarioConfig.patrol_margin \(10.0\) must be under half of area_size \(20.0\)$",
    ):
        ScenarioConfig(area_size=20.0)


# ------------------------------------------------------------------ M: the command line
def test_bound_check_refuses_a_controller_named_twice(capsys: pytest.CaptureFixture[str]) -> None:
    from multiseek.cli import main

    assert main(["bound-check", "--controllers", "hover,hover", "--episodes", "2"]) == 2
    assert (
        capsys.readouterr().err == "multiseek bound-check: error: controllers named twice: hover\n"
    )


def test_imitate_team_expert_settings_must_be_a_json_object(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    from multiseek.cli import main

    out = str(tmp_path / "t.pt")
    assert main(["imitate-team", "--expert-settings", "{bad json", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        "multiseek imitate-team: error: --expert-settings must be a JSON object, got '{bad json'"
        " (not JSON: Expecting property name"
    )
    assert err.count("\n") == 1 and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["mappo", "rllib"])
def test_a_file_that_is_no_policy_reads_unavailable(name: str, tmp_path: Path) -> None:
    """A text file, or a policy payload without its env_config, given as NAME=PATH is the
    one-line "unavailable" ValueError, not the unpickler's KeyError."""
    import torch

    from baselines.evaluate import build_controller
    from multiseek.policies import FORMAT

    config = ScenarioConfig(n_seekers=2 if name == "mappo" else 1, action_mode="continuous")
    text = tmp_path / "notes.pt"
    text.write_text("hello\n")
    with pytest.raises(ValueError, match=r"is unavailable: .*is not an exported policy"):
        build_controller(f"{name}={text}", config)
    bare = tmp_path / "bare.pt"
    torch.save({"format": FORMAT, "module_id": "seeker"}, bare)
    with pytest.raises(ValueError, match=r"unavailable: .*(holds no env_config|policy)"):
        build_controller(f"{name}={bare}", config)


def test_an_unknown_reset_option_warns_once_from_any_face() -> None:
    """The face the user called warns, and passes only the checked states inward, so the
    layers beneath it do not warn again."""
    for env in (
        multiseek.SeekerEnv(**SMALL),
        SeekerVectorEnv(2, **SMALL),
        multiseek.parallel_env(**SMALL),
    ):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            env.reset(seed=0, options={"foo": 1})
        assert len(caught) == 1, [str(w.message) for w in caught]


def test_integer_like_env_ids_and_generator_arrays_are_accepted() -> None:
    """``env_ids`` entries may be any integer-like value (numpy's, a 0-d torch tensor), and
    the checked resamplers take an object array of generators as ``Simulator.reset`` does."""
    import torch

    from multiseek.belief import resampling

    sim = _reset_sim(3)
    sim.reset([np.random.default_rng(1), np.random.default_rng(2)], env_ids=torch.tensor([0, 2]))
    sim.reset([np.random.default_rng(1)], env_ids=np.array([1]))
    generators = np.empty(2, dtype=object)
    generators[:] = [np.random.default_rng(0), np.random.default_rng(1)]
    weights = np.full((2, 5), 0.2)
    np.testing.assert_array_equal(
        resampling.stratified(weights, generators),
        resampling.stratified(weights, [np.random.default_rng(0), np.random.default_rng(1)]),
    )


def test_seeds_are_not_capped_like_physical_numbers() -> None:
    """The 1e12 cap is for float fields (an area of 1e300 m breaks float32); integer fields
    such as seeds take any non-negative integer, as ``check_seed`` does."""
    from multiseek.integrations.torchrl_mappo import TeamConfig

    assert TeamConfig(seed=2**40, eval_seed=2**40).seed == 2**40
    with pytest.raises(ValueError, match="area_size"):
        ScenarioConfig(area_size=1e300)
