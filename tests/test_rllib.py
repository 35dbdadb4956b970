"""Ray RLlib: the adapter's agent bookkeeping and render, two iterations of seeker + learned
target training on two CPUs with a checkpoint that restores, and the train-rllib command."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

if os.environ.get("CI") == "true":  # CI installs the rllib extra: a missing ray is a failure
    import ray.rllib  # noqa: F401
else:
    pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
import torch

from baselines.rllib_seeker import RLlibSeeker
from multiseek.config import ScenarioConfig
from multiseek.integrations import rllib as adapter

pytestmark = pytest.mark.rllib

#: small and quick: 200 particles, 20-step episodes
SMALL: dict[str, Any] = {
    "learned_target": True,
    "n_particles": 200,
    "max_steps": 20,
    "obs_mode": "rich",
}


def _random_actions(env: adapter.MultiSeekRLlibEnv, rng: np.random.Generator) -> dict[Any, Any]:
    return {str(a): int(rng.integers(0, 13)) for a in env.agents}


def test_adapter_keeps_agent_order_and_empties_agents_at_the_end() -> None:
    env = adapter.MultiSeekRLlibEnv({**SMALL, "n_seekers": 3, "n_targets": 2})
    order = ["seeker_0", "seeker_1", "seeker_2", "target_0", "target_1"]
    assert env.possible_agents == order
    assert list(env.observation_spaces or {}) == order and list(env.action_spaces or {}) == order
    assert env.agents == []
    obs, infos = env.reset(seed=3)
    assert env.agents == order and list(obs) == order
    rng = np.random.default_rng(0)
    for step in range(1, SMALL["max_steps"] + 1):
        obs, _, terms, truncs, infos = env.step(_random_actions(env, rng))
        last = step == SMALL["max_steps"]
        assert truncs["__all__"] is last and terms["__all__"] is False
        assert all(env.get_observation_space(a).contains(o) for a, o in obs.items())
    assert env.agents == [], "agents must be empty once the episode ended"
    assert (
        infos["seeker_0"]["episode_tracking_error"]
        == env.par_env.episode_metrics()["tracking_error"]
    )
    with pytest.raises(ValueError, match="after the episode ended"):
        env.step(dict.fromkeys(order, 0))
    env.reset(seed=4)
    assert env.agents == order


def test_reward_scale_scales_only_what_rllib_learns_from() -> None:
    plain = adapter.MultiSeekRLlibEnv(SMALL)
    scaled = adapter.MultiSeekRLlibEnv({**SMALL, "reward_scale": 0.25})
    plain.reset(seed=5)
    scaled.reset(seed=5)
    actions: dict[Any, Any] = {"seeker_0": 3, "target_0": 7}
    _, r1, _, _, i1 = plain.step(actions)
    _, r2, _, _, i2 = scaled.step(actions)
    assert r2 == pytest.approx({a: 0.25 * r for a, r in r1.items()})
    assert i1["seeker_0"]["entropy"] == i2["seeker_0"]["entropy"]
    with pytest.raises(ValueError, match="reward_scale"):
        adapter.MultiSeekRLlibEnv({**SMALL, "reward_scale": 0.0})


def test_adapter_renders_without_an_argument_and_passes_rllibs_checker() -> None:
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    env = adapter.MultiSeekRLlibEnv({**SMALL, "render_mode": "rgb_array"})
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.dtype == np.uint8
    check_multiagent_environments(adapter.MultiSeekRLlibEnv(SMALL))
    assert adapter.policy_for("seeker_7") == "seeker"
    assert adapter.policy_for("target_0") == "target"


def _state(algo: Any, module_id: str) -> dict[str, torch.Tensor]:
    return {k: torch.as_tensor(v) for k, v in algo.get_module(module_id).state_dict().items()}


def test_env_runners_are_seeded_from_the_training_seeds() -> None:
    """RLlib seeds env runner w's envs with config.seed + w: from ``training_seed``, not the
    evaluation seeds 0-99."""
    from multiseek.rng import training_seed

    assert adapter.build_config(SMALL, seed=3).seed == training_seed(3)
    assert adapter.build_config(SMALL, seed=None).seed is None
    # RLlib seeds numpy's global generator with seed + w: it must fit 32 bits for any seed
    for seed in (4, 5, 17, 10**6):
        folded = adapter.rllib_seed(seed, env_runners=4)
        assert 1_000_000 <= folded and folded + 4 + 1_000_000 < 2**32
    assert adapter.rllib_seed(4, env_runners=4) == training_seed(4)
    # a restored run's env runners start past the env steps it has trained
    assert adapter.rllib_seed(4, env_runners=4, start=600) == training_seed(4, 600)
    assert adapter.build_config(SMALL, seed=3, seed_start=600).seed == training_seed(3, 600)
    np.random.RandomState(adapter.build_config(SMALL, seed=5).seed + 1)  # what runner 1 seeds


def test_two_iterations_on_two_cpus_and_the_checkpoint_restores(tmp_path: Path) -> None:
    import ray
    from ray.rllib.algorithms.algorithm import Algorithm

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        config = adapter.build_config(
            SMALL, num_env_runners=1, train_batch_size=200, minibatch_size=100, num_epochs=2
        )
        algo = config.build_algo()
        figures = [adapter.iteration_figures(algo.train()) for _ in range(2)]
        for fig in figures:
            assert fig["episodes"] >= 1 and fig["env_steps"] >= 200
            for key in ("seeker_return", "target_return", "tracking_error_settled"):
                assert fig[key] is not None and math.isfinite(fig[key]), (key, fig)
            assert 0.0 <= fig["collision_rate"] <= 1.0
            assert fig["env_steps_per_s"] > 0
        # a zero-sum-ish pair: the seeker pays the entropy the target earns
        assert figures[-1]["seeker_return"] < 0 < figures[-1]["target_return"]
        ckpt = tmp_path / "ckpt"
        algo.save_to_path(str(ckpt))
        exported = adapter.export_policy(algo, tmp_path / "seeker_policy.pt", SMALL)
        before = {m: _state(algo, m) for m in ("seeker", "target")}
        algo.stop()

        restored = Algorithm.from_checkpoint(str(ckpt))
        try:
            for module_id, state in before.items():
                after = _state(restored, module_id)
                assert after.keys() == state.keys()
                for name, tensor in state.items():
                    assert torch.equal(after[name], tensor), (module_id, name)
            assert restored.iteration == 2
            fig = adapter.iteration_figures(restored.train())
            assert fig["iteration"] == 3 and math.isfinite(fig["seeker_return"])
        finally:
            restored.stop()
    finally:
        ray.shutdown()
    controller = RLlibSeeker(ScenarioConfig(**SMALL), path=exported)
    env = adapter.MultiSeekRLlibEnv(SMALL).unwrapped_env
    obs, _ = env.reset(seed=0)
    action = controller(obs["seeker_0"], env.belief_view("seeker_0"))
    assert env.action_space("seeker_0").contains(action)


def test_train_rllib_command_writes_the_json(tmp_path: Path) -> None:
    from multiseek.cli import main

    out = tmp_path / "run.json"
    argv = ["train-rllib", "--iterations", "1", "--n-particles", "200", "--max-steps", "20"]
    argv += ["--batch", "200", "--minibatch", "100", "--epochs", "1", "--num-cpus", "2"]
    argv += ["--json", str(out), "--plot", str(tmp_path / "curves.png"), "--no-progress"]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    (row,) = data["iterations"]
    for key in (
        "seeker_return",
        "target_return",
        "tracking_error_settled",
        "collision_rate",
        "env_steps_per_s",
    ):
        assert isinstance(row[key], float) and math.isfinite(row[key]), key
    assert data["meta"]["env_config"]["learned_target"] is True
    assert len(data["meta"]["env_runner_nodes"]) == 1
    assert (tmp_path / "curves.png").stat().st_size > 0


def test_a_restored_run_trains_on_new_episodes(tmp_path: Path) -> None:
    """``--restore`` continues past the episodes of the run it restores (its env runners were
    seeded as that run's, and its first iteration replayed that run's first, bit for bit); a
    checkpoint folder that exists is written again."""
    from multiseek.cli import main

    base = ["train-rllib", "--iterations", "1", "--n-particles", "100", "--max-steps", "20"]
    base += ["--batch", "200", "--minibatch", "100", "--epochs", "1", "--num-cpus", "2"]
    base += ["--no-progress", "--checkpoint", str(tmp_path / "ck")]
    assert main([*base, "--json", str(tmp_path / "a.json")]) == 0
    first = adapter.trained_env_steps(tmp_path / "ck")
    assert first >= 200
    assert main([*base, "--restore", str(tmp_path / "ck"), "--json", str(tmp_path / "b.json")]) == 0
    a, b = (json.loads((tmp_path / f"{n}.json").read_text())["iterations"][0] for n in "ab")
    assert a["seeker_return"] != b["seeker_return"]
    assert adapter.trained_env_steps(tmp_path / "ck") == first + b["env_steps"]


def test_iteration_figures_of_an_iteration_that_sampled_nothing() -> None:
    # RLlib reports NaN counts when its sample timeout passes with no episode done
    fig = adapter.iteration_figures(
        {"env_runners": {"num_env_steps_sampled": float("nan")}, "time_this_iter_s": 61.0}
    )
    assert fig["episodes"] == 0 and fig["env_steps"] == 0
    assert fig["seeker_return"] is None and fig["tracking_error_settled"] is None
    assert fig["env_steps_per_s"] is None and fig["wall_env_steps_per_s"] == 0.0
