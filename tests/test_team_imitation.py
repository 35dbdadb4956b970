"""DAgger from an expert controller to a team policy (``baselines.team_imitation``,
``multiseek imitate-team``): the rounds, the labels, the held scale, the fitted MLP, the
policy file the controller ``mappo`` flies, and bad settings."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from baselines.base import make
from baselines.team_imitation import (
    ImitationConfig,
    LabelledSeeker,
    build_mlp,
    collect,
    fit,
    imitate_team,
    mlp_layers,
)
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.policies import tanh_box_payload, tanh_normal_action
from multiseek.rollout import rollout
from multiseek.world.dynamics import DISCRETE_VELOCITIES

torch = pytest.importorskip("torch")

#: 100 particles, episodes of 30 steps
SMALL = {"n_particles": 100, "max_steps": 30}


def test_round_zero_is_the_expert_and_the_labels_are_its_actions() -> None:
    cfg = ImitationConfig(scenario=SMALL, workers=1)
    part = collect((cfg, None, [3]))
    assert part["observations"].shape == (2 * 30, 17)  # S = 2 rich: 6 own, 9 target, 2 other
    assert part["actions"].shape == (60, 2)
    # greedy's actions in a continuous env: one of the 13 velocities (12 headings, hold)
    dist = np.abs(part["actions"][:, None, :] - DISCRETE_VELOCITIES[None].astype(np.float32))
    assert np.all(dist.max(axis=-1).min(axis=1) < 1e-6)
    # the episode the expert flew is greedy's own episode
    config = cfg.env_config()
    env = MultiSeekEnv(config=config)
    greedy = make("greedy", config, seed=0)
    alone = rollout(env, dict.fromkeys(env.seekers, greedy), seed=3).metrics
    assert part["episodes"][0]["settled_m"] == pytest.approx(alone["tracking_error_settled"])


def test_the_mlp_flies_while_the_expert_labels() -> None:
    cfg = ImitationConfig(scenario=SMALL, workers=1)
    config = cfg.env_config()
    net = build_mlp(17, cfg)
    payload = tanh_box_payload(mlp_layers(net), config.to_dict(), "mappo_seeker", {})
    seeker = LabelledSeeker(make("greedy", config, seed=0), payload)
    env = MultiSeekEnv(config=config)
    rollout(env, dict.fromkeys(env.seekers, seeker), seed=4)
    assert len(seeker.observations) == len(seeker.actions) == 60
    # the scale rows are zero and biased to cfg.scale: a sample is tanh(loc + 0.1 z)
    out = net(torch.zeros(1, 17))
    z = torch.ones(1, 2)
    got = tanh_normal_action(payload, out.detach(), z)
    assert torch.allclose(got, torch.tanh(out[:, :2].detach() + 0.1 * z), atol=1e-6)


def test_fit_learns_a_mapping_and_holds_the_scale_rows() -> None:
    cfg = ImitationConfig(epochs=200, batch=64, lr=1e-2)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (256, 5)).astype(np.float32)
    actions = np.stack([np.sign(obs[:, 0]), np.zeros(256)], axis=1).astype(np.float32) * 0.9
    net = build_mlp(5, cfg)
    scale_rows = net[-1].weight[2:].detach().clone(), net[-1].bias[2:].detach().clone()
    loss = fit(net, obs, actions, cfg, torch.Generator().manual_seed(0))
    assert loss < 0.05
    assert torch.equal(net[-1].weight[2:], scale_rows[0])
    assert torch.equal(net[-1].bias[2:], scale_rows[1])


def test_imitate_team_rounds_and_policy_file(tmp_path: Path) -> None:
    cfg = ImitationConfig(rounds=2, episodes=2, workers=1, epochs=2, scenario=SMALL)
    run = imitate_team(cfg, tmp_path / "team.pt", progress=False)
    assert [r["flown_by"] for r in run.rounds] == ["expert", "mlp", "mlp"]
    assert [r["samples"] for r in run.rounds] == [2 * 2 * 30, 4 * 2 * 30, None]
    assert run.samples == 240
    assert all(math.isfinite(r["settled_m"]) for r in run.rounds)
    seeker = make("mappo", ScenarioConfig(n_seekers=2), path=tmp_path / "team.pt")
    assert seeker.train_config.n_particles == 100
    payload = torch.load(tmp_path / "team.pt", weights_only=True)
    assert payload["training"]["method"] == "dagger" and payload["training"]["rounds"] == 2


def test_the_mlp_is_built_without_touching_the_callers_torch_random_state(
    tmp_path: Path,
) -> None:
    """build_mlp (and so imitate_team) seeds torch's global generator for the initial weights
    on a fork of it: the caller's torch random state is the same afterwards, and the weights
    are cfg.seed's whatever the caller's state."""
    cfg = ImitationConfig(rounds=1, episodes=1, workers=1, epochs=1, scenario=SMALL)
    torch.manual_seed(5)
    before = torch.random.get_rng_state()
    first = mlp_layers(build_mlp(17, cfg))
    assert torch.equal(torch.random.get_rng_state(), before)
    torch.manual_seed(6)
    second = mlp_layers(build_mlp(17, cfg))
    for (w1, b1), (w2, b2) in zip(first, second, strict=True):
        assert torch.equal(w1, w2) and torch.equal(b1, b2)
    before = torch.random.get_rng_state()
    imitate_team(cfg, tmp_path / "team.pt", progress=False)
    assert torch.equal(torch.random.get_rng_state(), before)


def test_imitate_team_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, js = tmp_path / "t.pt", tmp_path / "t.json"
    args = ["imitate-team", "--rounds", "1", "--episodes", "1", "--workers", "1", "--epochs", "1"]
    files = ["--out", str(out), "--json", str(js)]
    code = main([*args, "--n-particles", "100", *files, "--no-progress"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "imitate-team" in printed and "expert" in printed and "mlp" in printed
    data = json.loads(js.read_text())
    assert [r["round"] for r in data["rounds"]] == [0, 1]
    assert out.is_file()
    assert main([*args, "--expert-settings", "[1]", "--out", str(out)]) == 2


def test_episodes_cycle_through_the_target_motions() -> None:
    cfg = ImitationConfig(scenario=SMALL, target_motions=("patrol", "constant_velocity"))
    assert [cfg.target_motion(s) for s in (20_000, 20_001, 20_002)] == [
        "patrol", "constant_velocity", "patrol",
    ]  # fmt: skip
    part = collect((cfg, None, [20_000, 20_001]))
    assert [e["target_motion"] for e in part["episodes"]] == ["patrol", "constant_velocity"]
    assert part["actions"].shape == (2 * 2 * 30, 2)
    assert ImitationConfig().target_motion(20_001) is None


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="obs_mode"):
        ImitationConfig(scenario={"obs_mode": "paper"})
    with pytest.raises(ValueError, match="unknown controller"):
        ImitationConfig(expert="nobody")
    with pytest.raises(ValueError, match="scale"):
        ImitationConfig(scale=0.005)
    with pytest.raises(ValueError, match="rounds"):
        ImitationConfig(rounds=0)
    with pytest.raises(ValueError, match="target_motions"):
        ImitationConfig(target_motions=("sideways",))
    with pytest.raises(ValueError, match="standoff_margin"):
        ImitationConfig(expert_settings={"standoff_margin": -1.0})
    with pytest.raises(ValueError, match="takes no setting 'bogus'"):
        ImitationConfig(expert_settings={"bogus": 1})
