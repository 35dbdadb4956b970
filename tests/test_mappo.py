"""MAPPO team training (``multiseek train-team``) and its controller ``mappo``: a few-iteration
run on a tiny config through the command line (JSON, plot, model), resume, the exported MLP
against the TorchRL actor, and the shipped two-seeker team in a PettingZoo episode."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("torchrl")

import torch

import multiseek
from baselines.base import make
from baselines.mappo import DEFAULT_PATH, MappoSeeker
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.integrations.torchrl import SEEKER_GROUP, MultiSeekTorchEnv
from multiseek.integrations.torchrl_mappo import (
    TeamConfig,
    build_actor,
    evaluate_actor,
    export_team_policy,
    train_team,
)

#: a tiny run: 4 envs of 10 steps, 100 particles, evaluations of 2 episodes every iteration
TINY = [
    "--num-envs", "4", "--steps-per-env", "10", "--max-steps", "10", "--n-particles", "100",
    "--minibatch", "20", "--epochs", "1", "--hidden", "16", "--eval-every", "1",
    "--eval-envs", "2", "--no-progress",
]  # fmt: skip


def _train(tmp_path: Path, iterations: int, *extra: str) -> tuple[int, dict[str, Any]]:
    paths = {"--out": "team.pt", "--json": "run.json", "--plot": "curve.png"}
    flags = [x for flag, name in paths.items() for x in (flag, str(tmp_path / name))]
    code = main(["train-team", *TINY, "--iterations", str(iterations), *flags, *extra])
    data = json.loads((tmp_path / "run.json").read_text()) if code == 0 else {}
    return code, data


def test_train_team_writes_json_plot_model_and_resumes(tmp_path: Path) -> None:
    code, run = _train(tmp_path, 2)
    assert code == 0
    assert [f["iteration"] for f in run["iterations"]] == [1, 2]
    assert run["env_steps"] == 2 * 4 * 10
    assert run["best"]["iteration"] in (1, 2)
    assert all("eval_tracking_error_settled" in f for f in run["iterations"])
    assert (tmp_path / "curve.png").stat().st_size > 0
    assert (tmp_path / "team.ckpt").is_file()
    seeker = make("mappo", ScenarioConfig(n_seekers=2), path=tmp_path / "team.pt")
    assert seeker.train_config.n_particles == 100

    code, resumed = _train(tmp_path, 3, "--resume")
    assert code == 0
    assert [f["iteration"] for f in resumed["iterations"]] == [1, 2, 3]
    assert resumed["iterations"][:2] == run["iterations"]
    assert resumed["env_steps"] == 3 * 4 * 10

    # another setup does not continue this checkpoint
    other = ["--iterations", "4", "--lr", "0.01", "--resume", "--out", str(tmp_path / "team.pt")]
    code = main(["train-team", *TINY, *other])
    assert code == 2


def test_resume_needs_a_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--resume"):
        train_team(TeamConfig(iterations=1), tmp_path / "t.pt", tmp_path / "none.ckpt", True)


def test_team_config_rejects_bad_fields() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        TeamConfig(num_envs=0)
    with pytest.raises(ValueError, match="obs_mode"):
        TeamConfig(scenario={"obs_mode": "paper"})
    with pytest.raises(ValueError, match="gamma"):
        TeamConfig(gamma=1.5)


def test_exported_policy_acts_like_the_torchrl_actor(tmp_path: Path) -> None:
    cfg = TeamConfig(hidden=16, scenario={"n_particles": 100})
    env = MultiSeekTorchEnv(3, config=cfg.train_config(), seed=5)
    torch.manual_seed(0)
    actor = build_actor(env, cfg)
    export_team_policy(actor, cfg.train_config(), tmp_path / "p.pt", {})
    td = env.reset()
    with torch.no_grad():
        dist = actor.get_dist(td)
        mean = dist.deterministic_sample.numpy()  # TanhNormal: tanh(loc) in [-1, 1]
        params = actor.module[0](td.clone())
    loc = params.get((SEEKER_GROUP, "loc")).numpy()
    scale = params.get((SEEKER_GROUP, "scale")).numpy()
    obs = td.get((SEEKER_GROUP, "observation")).numpy()
    by_mean = MappoSeeker(cfg.eval_config(), path=tmp_path / "p.pt", sample=False)
    got = np.array([[by_mean.velocity(obs[b, s]) for s in range(2)] for b in range(3)])
    np.testing.assert_allclose(got, mean, atol=1e-5)
    # a sample: tanh(loc + scale * z) with z from the controller's generator
    sampler = MappoSeeker(cfg.eval_config(), seed=11, path=tmp_path / "p.pt")
    z = np.random.default_rng(11).standard_normal((3, 2, 2))
    got = np.array([[sampler.velocity(obs[b, s]) for s in range(2)] for b in range(3)])
    np.testing.assert_allclose(got, np.tanh(loc + scale * z), atol=1e-5)
    # the batched evaluation flies the same episodes with the actor and with its file
    small = ScenarioConfig(**{**cfg.eval_config().to_dict(), "n_particles": 100, "max_steps": 30})
    from_actor = evaluate_actor(actor, small, 2, seed=7)
    from_file = evaluate_actor(tmp_path / "p.pt", small, 2, seed=7)
    assert from_actor == pytest.approx(from_file, nan_ok=True)
    assert math.isfinite(from_actor["tracking_error_settled"])


@pytest.mark.parametrize("action_mode", ["continuous", "discrete"])
def test_shipped_team_flies_a_two_seeker_pettingzoo_episode(action_mode: str) -> None:
    assert DEFAULT_PATH.is_file()
    env = multiseek.parallel_env(
        n_seekers=2, max_steps=15, n_particles=300, action_mode=action_mode
    )
    observations, _ = env.reset(seed=3)
    seekers = {a: make("mappo", env.config) for a in env.agents}
    assert all(s.rebuild for s in seekers.values())  # the default obs_mode is paper
    steps = 0
    while env.agents:
        actions = {}
        for agent in env.agents:
            action = seekers[agent](observations[agent], env.belief_view(agent))
            assert env.action_space(agent).contains(
                np.asarray(action, dtype=np.float32) if action_mode == "continuous" else action
            )
            actions[agent] = action
        observations, _, _, _, _ = env.step(actions)
        steps += 1
    assert steps == 15


def test_mappo_refuses_another_team_size_or_policy() -> None:
    with pytest.raises(ValueError, match="2 seeker"):
        make("mappo", ScenarioConfig(n_seekers=1))
    from multiseek import models

    with pytest.raises(ValueError, match="mappo_seeker"):
        make("mappo", ScenarioConfig(n_seekers=2), path=models.path("rllib_seeker.pt"))
