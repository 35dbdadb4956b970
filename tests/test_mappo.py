"""MAPPO team training (``multiseek train-team``) and its controller ``mappo``: a few-iteration
run on a tiny config through the command line (JSON, plot, model), resume, the exported MLP
against the TorchRL actor, and the shipped two-seeker team in a PettingZoo episode."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from script_helpers import load_benchmark

pytest.importorskip("torchrl")

import torch

import multiseek
from baselines.base import make
from baselines.mappo import (
    DEFAULT_PATH,
    MIXED_PATHS,
    TARGET_MODULE_ID,
    MappoSeeker,
    MappoTarget,
)
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.integrations import torchrl_mappo
from multiseek.integrations.torchrl import SEEKER_GROUP, TARGET_GROUP, MultiSeekTorchEnv
from multiseek.integrations.torchrl_mappo import (
    TARGET_RETURN,
    TeamConfig,
    build_actor,
    evaluate_actor,
    export_team_policy,
    target_policy_path,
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
    # a resume whose --iterations are already done trains nothing (it ran one more)
    code, again = _train(tmp_path, 3, "--resume")
    assert code == 0 and [f["iteration"] for f in again["iterations"]] == [1, 2, 3]

    # another setup does not continue this checkpoint
    other = ["--iterations", "4", "--lr", "0.01", "--resume", "--out", str(tmp_path / "team.pt")]
    code = main(["train-team", *TINY, *other])
    assert code == 2


def test_train_team_makes_the_snapshots_folder(tmp_path: Path) -> None:
    """``--snapshots runs/x/snapshots`` on a fresh clone: the folder is made (as for --out);
    a file there is refused before any training."""
    snapshots = tmp_path / "runs" / "x" / "snapshots"
    code, _ = _train(tmp_path, 1, "--snapshots", str(snapshots))
    assert code == 0
    assert sorted(p.name for p in snapshots.iterdir()) == ["iter1.pt"]
    (tmp_path / "file").write_text("x")
    assert _train(tmp_path, 1, "--snapshots", str(tmp_path / "file"))[0] == 2


def test_training_episodes_start_from_the_training_seeds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The training envs start at ``training_seed`` (not the evaluation seeds 0-99), and a
    resumed run past the sub-envs' seeds of the iterations before it."""
    from multiseek.rng import training_seed

    seeds: list[int | None] = []
    init = MultiSeekTorchEnv.__init__

    def record(self: Any, *args: Any, seed: int | None = None, **kwargs: Any) -> None:
        seeds.append(seed)
        init(self, *args, seed=seed, **kwargs)

    monkeypatch.setattr(MultiSeekTorchEnv, "__init__", record)
    assert _train(tmp_path, 1, "--eval-every", "0")[0] == 0
    assert seeds[0] == training_seed(0)
    seeds.clear()
    assert _train(tmp_path, 2, "--eval-every", "0", "--resume")[0] == 0
    assert seeds[0] == training_seed(0, 1 * 4)  # one iteration of 4 sub-envs before


def test_training_keeps_the_callers_torch_random_state(tmp_path: Path) -> None:
    """train_team seeds torch's global generator for its own run (on a fork of it): the
    caller's torch random state is the same after the run as before, and a run with another
    caller state trains the same network."""
    cfg = TeamConfig(
        num_envs=4,
        steps_per_env=10,
        scenario={"n_particles": 100, "max_steps": 10},
        minibatch=20,
        epochs=1,
        hidden=16,
        eval_every=0,
        iterations=1,
    )
    layers = []
    for caller_seed in (5, 6):
        torch.manual_seed(caller_seed)
        before = torch.random.get_rng_state()
        train_team(cfg, tmp_path / f"team{caller_seed}.pt", progress=False)
        assert torch.equal(torch.random.get_rng_state(), before)
        layers.append(torch.load(tmp_path / f"team{caller_seed}.pt", weights_only=True)["layers"])
    assert repr(layers[0]) == repr(layers[1])


def test_resume_needs_a_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--resume"):
        train_team(TeamConfig(iterations=1), tmp_path / "t.pt", tmp_path / "none.ckpt", True)


def test_team_config_rejects_bad_fields() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        TeamConfig(num_envs=0)
    with pytest.raises(ValueError, match="eval_envs"):
        TeamConfig(eval_envs=0)
    with pytest.raises(ValueError, match="obs_mode"):
        TeamConfig(scenario={"obs_mode": "paper"})
    with pytest.raises(ValueError, match="gamma"):
        TeamConfig(gamma=1.5)
    with pytest.raises(ValueError, match="learned_target"):
        TeamConfig(co_train_target=True, scenario={"learned_target": True})
    with pytest.raises(ValueError, match="co_train_target"):
        TeamConfig(co_train_target=True, scenario={"target_action_mode": "discrete"})
    with pytest.raises(ValueError, match="co_train_target"):
        TeamConfig(co_train_target=1)  # type: ignore[arg-type]
    assert not TeamConfig().train_config().learned_target
    assert TeamConfig(co_train_target=True).train_config().learned_target
    assert not TeamConfig(co_train_target=True).eval_config().learned_target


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


@pytest.mark.parametrize(
    ("controller", "n_seekers"), [("mappo", 2), ("mappo_mixed", 2), ("mappo_mixed", 3)]
)
@pytest.mark.parametrize("action_mode", ["continuous", "discrete"])
def test_shipped_team_flies_a_pettingzoo_episode(
    action_mode: str, controller: str, n_seekers: int
) -> None:
    assert DEFAULT_PATH.is_file() and all(p.is_file() for p in MIXED_PATHS.values())
    env = multiseek.parallel_env(
        n_seekers=n_seekers, max_steps=15, n_particles=300, action_mode=action_mode
    )
    observations, _ = env.reset(seed=3)
    seekers = {a: make(controller, env.config) for a in env.agents}
    if controller == "mappo_mixed":  # trained on both targets (MAPPO.md)
        trained = next(iter(seekers.values())).train_config
        assert trained.target_motions == ("patrol", "constant_velocity")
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
    with pytest.raises(ValueError, match="n_seekers=4"):
        make("mappo_mixed", ScenarioConfig(n_seekers=4))
    with pytest.raises(ValueError, match="2 seeker"):  # another size's file, by path
        make("mappo_mixed", ScenarioConfig(n_seekers=3), path=MIXED_PATHS[2])
    from multiseek import models

    with pytest.raises(ValueError, match="mappo_seeker"):
        make("mappo", ScenarioConfig(n_seekers=2), path=models.path("rllib_seeker.pt"))


#: a tiny co-training run: 2 envs of 10 steps, 2 minibatches of 10 per iteration
TINY_SCENARIO = {"n_particles": 100, "max_steps": 10}
TINY_SIZES = {"num_envs": 2, "steps_per_env": 10, "minibatch": 10, "epochs": 1, "hidden": 16}
TINY_CO_TRAIN = TeamConfig(
    **TINY_SIZES, co_train_target=True, eval_every=1, eval_envs=2, scenario=TINY_SCENARIO
)


def _networks_changed(before: dict[str, Any], after: dict[str, Any]) -> dict[str, bool]:
    """For the actor and the critic of a loss state dict, whether any parameter changed."""
    return {
        net: any(
            not torch.equal(before[k], after[k]) for k in before if k.startswith(f"{net}_params")
        )
        for net in ("actor_network", "critic_network")
    }


def test_co_training_updates_both_learners_and_resumes(tmp_path: Path) -> None:
    ckpt = tmp_path / "team.ckpt"
    states: list[dict[str, Any]] = []

    def keep_state(run: Any) -> None:
        states.append(torch.load(ckpt, weights_only=False))

    cfg = dataclasses.replace(TINY_CO_TRAIN, iterations=2)
    snapshots = tmp_path / "snapshots"
    snapshots.mkdir()
    run = train_team(
        cfg, tmp_path / "team.pt", ckpt, progress=False, on_iteration=keep_state,
        snapshots=snapshots,
    )  # fmt: skip
    assert sorted(p.name for p in snapshots.iterdir()) == [
        "iter1.pt", "iter1.target.pt", "iter2.pt", "iter2.target.pt",
    ]  # fmt: skip
    assert [f["iteration"] for f in run.iterations] == [1, 2]
    assert all(math.isfinite(f[TARGET_RETURN]) for f in run.iterations)
    assert all(math.isfinite(f["target_loss"]) for f in run.iterations)
    # both learners' actors and critics moved during the second iteration
    for key in ("loss", "target_loss"):
        changed = _networks_changed(states[0][key], states[1][key])
        assert changed == {"actor_network": True, "critic_network": True}, key
    # Adam steps: 2 iterations of 2 minibatches
    assert all(int(s["step"]) == 4 for s in states[1]["target_optimiser"]["state"].values())
    # the target's policy file beside the team's
    target_file = target_policy_path(tmp_path / "team.pt")
    assert target_file == tmp_path / "team.target.pt" and target_file.is_file()

    resumed = train_team(
        dataclasses.replace(cfg, iterations=3), tmp_path / "team.pt", ckpt, resume=True,
        progress=False,
    )  # fmt: skip
    assert [f["iteration"] for f in resumed.iterations] == [1, 2, 3]
    assert resumed.iterations[:2] == run.iterations
    final = torch.load(ckpt, weights_only=False)
    # the resumed learners continued from the checkpoint: their Adam counts 3 iterations
    for key in ("optimiser", "target_optimiser"):
        assert all(int(s["step"]) == 6 for s in final[key]["state"].values()), key
    assert _networks_changed(states[1]["target_loss"], final["target_loss"])["actor_network"]
    # a seeker-only run does not continue a co-training checkpoint
    with pytest.raises(ValueError, match="another setup"):
        train_team(
            dataclasses.replace(cfg, iterations=3, co_train_target=False), None, ckpt, True,
            progress=False,
        )  # fmt: skip


def test_exported_target_acts_like_the_torchrl_target_actor(tmp_path: Path) -> None:
    cfg = TINY_CO_TRAIN
    env = MultiSeekTorchEnv(3, config=cfg.train_config(), seed=5)
    torch.manual_seed(0)
    actor = build_actor(env, cfg, TARGET_GROUP)
    path = tmp_path / "t.target.pt"
    export_team_policy(
        actor, cfg.train_config(), path, {}, module_id=torchrl_mappo.TARGET_MODULE_ID
    )
    assert torchrl_mappo.TARGET_MODULE_ID == TARGET_MODULE_ID
    td = env.reset()
    with torch.no_grad():
        mean = actor.get_dist(td).deterministic_sample.numpy()  # (3, 1, 2)
    obs = td.get((TARGET_GROUP, "observation")).numpy()
    target = MappoTarget(cfg.train_config(), path, sample=False)
    got = np.array([[target(obs[b, 0])] for b in range(3)])
    np.testing.assert_allclose(got, mean, atol=1e-5)
    with pytest.raises(ValueError, match="learned_target"):
        MappoTarget(cfg.eval_config(), path)
    with pytest.raises(ValueError, match="mappo_target"):
        MappoTarget(cfg.train_config(), DEFAULT_PATH)


def test_train_team_co_train_target_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["train-team", "--help"])
    assert "--co-train-target" in capsys.readouterr().out
    code, run = _train(tmp_path, 2, "--co-train-target")
    assert code == 0
    assert run["config"]["co_train_target"] is True
    assert all(TARGET_RETURN in f for f in run["iterations"])
    assert (tmp_path / "curve.png").stat().st_size > 0
    assert "target return" in capsys.readouterr().out
    # the exported pair flies a PettingZoo episode with the learned target (the env's default
    # discrete actions: the target's velocity becomes its nearest heading)
    env = multiseek.parallel_env(n_seekers=2, max_steps=5, n_particles=100, learned_target=True)
    observations, _ = env.reset(seed=1)
    policies: dict[str, Any] = {"target_0": MappoTarget(env.config, tmp_path / "team.target.pt")}
    for seeker in env.seekers:
        policies[seeker] = make("mappo", env.config, path=tmp_path / "team.pt")
    steps = 0
    while env.agents:
        actions = {a: policies[a](observations[a], env.belief_view(a)) for a in env.agents}
        assert env.action_space("target_0").contains(actions["target_0"])
        observations, _, _, _, _ = env.step(actions)
        steps += 1
    assert steps == 5


def test_cotrain_eval_plays_the_pair_against_both_targets(tmp_path: Path) -> None:
    """``benchmarks/cotrain_eval.py`` on a (untrained) two-seeker pair: the co-trained team
    and a scripted controller against the patrol and the learned target, the paired
    difference on the learned rows, the markdown a line per row."""
    module = load_benchmark("cotrain_eval")
    cfg = dataclasses.replace(TINY_CO_TRAIN, n_seekers=2)
    env = MultiSeekTorchEnv(2, config=cfg.train_config(), seed=0)
    torch.manual_seed(0)
    team, target = tmp_path / "pair.pt", tmp_path / "pair.target.pt"
    export_team_policy(build_actor(env, cfg), cfg.train_config(), team, {})
    export_team_policy(
        build_actor(env, cfg, TARGET_GROUP), cfg.train_config(), target, {},
        module_id=torchrl_mappo.TARGET_MODULE_ID,
    )  # fmt: skip
    outs = [
        module.run((c, t, str(team), str(target), [0, 1]))
        for c in ("circle", "cotrained")
        for t in module.TARGETS
    ]
    rows = module.summarize({(o["controller"], o["target"]): o["episodes"] for o in outs})
    assert [(r["controller"], r["target"]) for r in rows] == [
        ("circle", "patrol"), ("circle", "learned"), ("cotrained", "patrol"),
        ("cotrained", "learned"),
    ]  # fmt: skip
    for r in rows:
        assert r["episodes"] == 2 and np.isfinite(r["settled_m"]) and r["settled_m"] >= 0
        assert ("diff_to_patrol_m" in r) == (r["target"] == "learned")
    assert len(module.markdown(rows).splitlines()) == 2 + len(rows)


def test_warm_start_loads_a_team_policy_and_the_warmup_holds_the_actor(tmp_path: Path) -> None:
    """``init_policy``: the actor starts from the file's layers; ``critic_warmup``: during the
    warm-up iterations only the critic moves."""
    cfg = TeamConfig(**TINY_SIZES, eval_every=0, scenario=TINY_SCENARIO)
    env = MultiSeekTorchEnv(2, config=cfg.train_config(), seed=3)
    torch.manual_seed(123)  # another initialisation than train_team's seed 0
    source = build_actor(env, cfg)
    export_team_policy(source, cfg.train_config(), tmp_path / "init.pt", {})
    ckpt = tmp_path / "team.ckpt"
    states: list[dict[str, Any]] = []
    warm = dataclasses.replace(
        cfg, iterations=2, init_policy=str(tmp_path / "init.pt"), critic_warmup=1
    )
    train_team(
        warm, tmp_path / "team.pt", ckpt, progress=False,
        on_iteration=lambda run: states.append(torch.load(ckpt, weights_only=False)),
    )  # fmt: skip
    actor_keys = [k for k in states[0]["loss"] if k.startswith("actor_network_params")]
    exported = torch.load(tmp_path / "init.pt", weights_only=True)["layers"]
    loaded = [states[0]["loss"][k] for k in sorted(actor_keys)]
    # after the warm-up iteration the actor is still the file's, tensor for tensor
    assert len(loaded) == 2 * len(exported)
    assert {tuple(t.shape) for t in loaded} == {tuple(t.shape) for layer in exported for t in layer}
    assert all(any(torch.equal(t, x) for layer in exported for x in layer) for t in loaded)
    changed = _networks_changed(states[0]["loss"], states[1]["loss"])
    assert changed == {"actor_network": True, "critic_network": True}
    # a file of other widths, or not a team policy, is refused by name
    wide = dataclasses.replace(cfg, hidden=32)
    export_team_policy(build_actor(env, wide), wide.train_config(), tmp_path / "wide.pt", {})
    with pytest.raises(ValueError, match=r"wide\.pt"):
        train_team(
            dataclasses.replace(cfg, iterations=1, init_policy=str(tmp_path / "wide.pt")),
            None, None, progress=False,
        )  # fmt: skip
    with pytest.raises(ValueError, match="init_policy"):
        TeamConfig(init_policy=str(tmp_path / "missing.pt"))
    with pytest.raises(ValueError, match="critic_warmup"):
        TeamConfig(critic_warmup=-1)


def test_select_team_ranks_candidates_as_train_team_does(tmp_path: Path) -> None:
    """``benchmarks/select_team.py``: every candidate on the same tuning episodes, ranked by
    ``selection_order``."""
    module = load_benchmark("select_team")
    cfg = TeamConfig(hidden=16, scenario={"n_particles": 100})
    env = MultiSeekTorchEnv(2, config=cfg.train_config(), seed=5)
    paths = []
    for seed in (1, 2):
        torch.manual_seed(seed)
        paths.append(tmp_path / f"p{seed}.pt")
        export_team_policy(build_actor(env, cfg), cfg.train_config(), paths[-1], {})
    rows = module.evaluate(paths, 2, 10_000, 0.01)
    assert sorted(r["policy"] for r in rows) == sorted(str(p) for p in paths)
    order = [torchrl_mappo.selection_order(r, 0.01) for r in rows]
    assert order == sorted(order)
    assert len(module.markdown(rows).splitlines()) == 4


def test_train_team_on_a_target_motion_mixture(tmp_path: Path) -> None:
    """``--target-motions``: the training and evaluation scenarios draw each episode's target
    motion from the list (``ScenarioConfig.target_motions``)."""
    mixture = ("patrol", "constant_velocity")
    cfg = TeamConfig(scenario={"target_motions": mixture})
    assert cfg.train_config().target_motions == mixture
    assert cfg.eval_config().target_motions == mixture
    assert TeamConfig().eval_config().target_motions == ()
    with pytest.raises(ValueError, match="target_motions"):
        TeamConfig(scenario={"target_motions": ("patrol", "orbit")})
    code, run = _train(tmp_path, 1, "--target-motions", "patrol,constant_velocity")
    assert code == 0
    assert tuple(run["config"]["scenario"]["target_motions"]) == mixture
