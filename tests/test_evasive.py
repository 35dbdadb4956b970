"""Evasive targets: TargetEnv under the checkers, a short-trained target saves, loads and acts,
an evasive target obeys the physics, the shipped model loads, train-target end to end, and the
scripted zigzag target."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines import evasive
from baselines.base import make
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout
from multiseek.world.dynamics import ZIGZAG_PERIOD, ZIGZAG_TURN_DEG
from multiseek.wrappers import TargetEnv

SMALL = ScenarioConfig(n_particles=200)
TINY_NET: dict[str, Any] = {"policy_kwargs": {"net_arch": [16, 16]}}


def _target_env(config: ScenarioConfig = SMALL) -> TargetEnv:
    cfg = evasive.evasive_config(config)
    return TargetEnv(seeker_policy=make("circle", cfg, seed=0), config=cfg)


def test_target_env_passes_gymnasium_and_sb3_checkers() -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = _target_env()
    assert env.action_space.shape == (2,) and env.action_space.dtype == np.float32
    gym_check(env, skip_render_check=True)
    sb3_check(_target_env(), warn=True)


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A TD3 target trained for 300 steps against circle, saved with its sidecar."""
    seeker = evasive.named_seeker("circle", SMALL.replace(target_reward="tracking_error"))
    model = evasive.train_target(seeker, 300, seed=1, sb3_overrides=TINY_NET)
    path = tmp_path_factory.mktemp("evasive") / "target.zip"
    cfg = evasive.target_scenario(seeker.config)
    evasive.save_target(model, path, {"algo": "td3", "config": cfg.to_dict(), "timesteps": 300})
    return path


def test_short_trained_target_saves_loads_and_acts(trained: Path) -> None:
    policy = evasive.load_target(trained)
    assert policy.train_config.learned_target and policy.train_config.target_reward == (
        "tracking_error"
    )
    env = _target_env()
    obs, _ = env.reset(seed=2)
    for _ in range(5):
        action = policy(obs, env.belief_view())
        assert env.action_space.contains(action)
        obs, reward, *_ = env.step(action)
        assert math.isfinite(reward)
    # discrete target actions: the nearest of the 12 headings
    discrete = evasive.load_target(trained, SMALL.replace(learned_target=True))
    assert discrete(obs, None) in range(13)


def _physics_episode(policy: evasive.TargetPolicy, seed: int) -> None:
    cfg = evasive.evasive_config(SMALL)
    env = MultiSeekEnv(config=cfg)
    limit = cfg.target_speed * cfg.dt * (1 + 1e-9)

    def check(e: MultiSeekEnv) -> None:
        t = e.simulator.state.targets[0]
        assert np.all(t[:, :2] >= 0.0) and np.all(t[:, :2] <= cfg.area_size)
        assert np.all(np.linalg.norm(t[:, 2:], axis=-1) <= cfg.target_speed * (1 + 1e-9))

    previous: list[np.ndarray] = []

    def step_check(e: MultiSeekEnv) -> None:
        check(e)
        pos = e.simulator.state.targets[0, :, :2].copy()
        if previous:  # displacement per step (a wall reflection only shortens it)
            assert np.all(np.linalg.norm(pos - previous[-1], axis=-1) <= limit)
        previous.append(pos)

    policies: dict[str, Any] = {"seeker_0": make("circle", cfg, seed=0), "target_0": policy}
    episode = rollout(env, policies, seed=seed, on_step=step_check)
    assert len(previous) == cfg.max_steps + 1
    assert math.isfinite(episode.metrics["tracking_error_settled"])


def test_evasive_target_stays_inside_and_obeys_its_speed_limit(trained: Path) -> None:
    policies = [evasive.load_target(trained, evasive.evasive_config(SMALL))]
    if evasive.EVASIVE_MODEL.is_file():
        policies.append(evasive.load_evasive_target(evasive.evasive_config(SMALL)))
    for policy in policies:
        for seed in (0, 1):
            _physics_episode(policy, seed)


def test_shipped_evasive_target_loads_and_acts() -> None:
    if not evasive.EVASIVE_MODEL.is_file():
        pytest.skip("no shipped evasive target")
    cfg = evasive.evasive_config()
    policy = evasive.load_evasive_target(cfg)
    meta = policy.meta
    assert meta["algo"] == "td3" and meta["trained_against"]
    env = MultiSeekEnv(config=cfg)
    obs, _ = env.reset(seed=0)
    assert env.action_space("target_0").contains(policy(obs["target_0"], None))
    with pytest.raises(ValueError, match="seeker"):
        evasive.load_evasive_target(cfg.replace(n_seekers=2))


def test_missing_or_corrupt_model_is_a_value_error_naming_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "nope.zip"
    with pytest.raises(ValueError, match=r"nope\.zip"):
        evasive.load_evasive_target(path=missing)
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"bad\.json"):  # no sidecar
        evasive.load_target(bad)
    bad.with_suffix(".json").write_text(json.dumps({"algo": "td3", "config": {}}))
    with pytest.raises(ValueError, match=r"bad\.zip"):
        evasive.load_target(bad)
    bad.with_suffix(".json").write_text("{broken")
    with pytest.raises(ValueError, match=r"bad\.json"):
        evasive.load_target(bad)


def test_evaluate_gives_two_seekers_the_same_episodes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Common random numbers: ``evaluate`` plays episode ``seed + k`` for every seeker, so a
    hovering and an orbiting seeker meet the same scripted targets (the whole trajectory) and,
    against the shipped evasive target, the same initial target states."""
    import baselines.evasive.seekers as seekers_module

    played: list[tuple[int | None, np.ndarray]] = []

    def recording_rollout(env: MultiSeekEnv, policies: Any, seed: int | None = None) -> Any:
        states: list[np.ndarray] = []

        def record(e: MultiSeekEnv) -> None:
            states.append(e.simulator.state.targets[0].copy())

        episode = rollout(env, policies, seed=seed, on_step=record)
        played.append((seed, np.array(states)))
        return episode

    monkeypatch.setattr(seekers_module, "rollout", recording_rollout)
    cfg = SMALL.replace(max_steps=30)
    runs = {}
    for name in ("hover", "circle"):
        played.clear()
        factory = lambda c, name=name: make(name, c, seed=0)  # noqa: E731
        metrics = evasive.evaluate(factory, cfg, None, episodes=2, seed=5)
        runs[name] = (metrics, list(played))
    (hover, hover_eps), (circle, circle_eps) = runs["hover"], runs["circle"]
    assert [seed for seed, _ in hover_eps] == [seed for seed, _ in circle_eps] == [5, 6]
    for (_, a), (_, b) in zip(hover_eps, circle_eps, strict=True):
        np.testing.assert_array_equal(a, b)
    assert hover["tracking_error"] != circle["tracking_error"]  # the seekers flew differently
    evasive_cfg = evasive.evasive_config(cfg)
    target = evasive.load_evasive_target(evasive_cfg)
    starts = []
    for name in ("hover", "circle"):
        played.clear()
        factory = lambda c, name=name: make(name, c, seed=0)  # noqa: E731
        evasive.evaluate(factory, evasive_cfg, target, episodes=2, seed=5)
        starts.append([states[0] for _, states in played])
    for a, b in zip(*starts, strict=True):
        np.testing.assert_array_equal(a, b)


def test_train_target_cli_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "target.zip"
    js = tmp_path / "rounds.json"
    argv = [
        "train-target",
        "--seeker",
        "circle",
        "--timesteps",
        "100",
        "--episodes",
        "2",
        "--rounds",
        "1",
        "--respond",
        "belief",
        "--n-particles",
        "100",
        "--out",
        str(out),
        "--json",
        str(js),
        "--no-progress",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "round" in text and "patrol" in text
    for name in (
        "target.zip",
        "target.json",
        "target.round0.zip",
        "target.round1.zip",
        "target.rounds.json",
    ):
        assert (tmp_path / name).is_file(), name
    rows = json.loads(js.read_text())["rounds"]
    assert [(r["round"], r["target"]) for r in rows] == [
        (0, "patrol"),
        (0, "target 0"),
        (1, "patrol"),
        (1, "target 0"),
        (1, "target 1"),
    ]
    meta = json.loads((tmp_path / "target.json").read_text())
    assert meta["config"]["motion_model"] == "manoeuvre" and meta["round"] == 1
    policy = evasive.load_target(out)
    assert policy.train_config.target_actions == "continuous"


def test_seeker_retrained_against_a_target_acts(trained: Path) -> None:
    target = evasive.load_target(trained)
    cfg = evasive.target_scenario(SMALL.replace(motion_model="manoeuvre", max_steps=20))
    seeker = evasive.train_seeker(target, cfg, 100, seed=0, sb3_overrides=TINY_NET)
    assert seeker.config.action_mode == "continuous"
    m = evasive.evaluate(seeker.factory, seeker.config, target, episodes=1)
    assert math.isfinite(m["tracking_error_settled"])


def test_train_target_cli_rejects_bad_input(tmp_path: Path) -> None:
    assert (
        main(
            [
                "train-target",
                "--seeker",
                "circle",
                "--rounds",
                "-1",
                "--out",
                str(tmp_path / "t.zip"),
            ]
        )
        == 2
    )
    assert main(["train-target", "--seeker", "circle", "--out", "/dev/null/t.zip"]) == 2
    with pytest.raises(ValueError, match="unknown controller"):
        evasive.alternate("no-such-seeker", timesteps=10, episodes=1, out=tmp_path / "t.zip")
    # --init is checked before round 0's evaluation: a seeker's model, or a missing file
    for init, words in (("multiseek/models/td3.zip", "a seeker's model"), ("no.zip", "does not")):
        with pytest.raises(ValueError, match=words):
            evasive.alternate(
                "circle", timesteps=10, episodes=10**6, out=tmp_path / "t.zip", init=init
            )
    # the round table must not overwrite the model's sidecar (nor the round report)
    for clash in ("t.json", "t.rounds.json"):
        argv = ["train-target", "--seeker", "circle", "--out", str(tmp_path / "t.zip")]
        assert main([*argv, "--json", str(tmp_path / clash)]) == 2
    assert main([*argv, "--max-collisions", "-3"]) == 2
    assert main([*argv, "--eval-seed", "-5"]) == 2


# -------------------------------------------------------------------------------- zigzag


def test_zigzag_turns_sixty_degrees_alternately_every_ten_steps() -> None:
    cfg = SMALL.replace(target_motion="zigzag", max_steps=60)
    env = MultiSeekEnv(config=cfg)
    for seed in range(5):
        env.reset(seed=seed)
        headings, speeds, positions = [], [], []
        while env.agents:
            env.step({"seeker_0": 12})
            t = env.simulator.state.targets[0, 0]
            headings.append(math.atan2(t[3], t[2]))
            speeds.append(math.hypot(t[2], t[3]))
            positions.append(t[:2].copy())
        np.testing.assert_allclose(speeds, cfg.target_speed)
        pos = np.asarray(positions)
        assert np.all((pos >= 0) & (pos <= cfg.area_size))
        turns = np.degrees(np.angle(np.exp(1j * np.diff(headings))))
        bounced = np.abs(np.abs(turns) - ZIGZAG_TURN_DEG) > 1e-6
        at = np.nonzero(np.abs(turns) > 1e-6)[0] + 1  # index of the first step after a turn
        period_turns = [k for k in at if k % ZIGZAG_PERIOD == 0 and not bounced[k - 1]]
        if pos[:, 0].min() > 20 and pos[:, 1].min() > 20 and pos.max() < cfg.area_size - 20:
            # no wall in reach: a turn exactly every ZIGZAG_PERIOD steps, alternating sign
            assert list(at) == list(range(ZIGZAG_PERIOD, cfg.max_steps, ZIGZAG_PERIOD))
            signs = np.sign(turns[at - 1])
            assert np.all(signs[1:] == -signs[:-1])
        assert period_turns, "at least one +-60 deg turn"
        for k in period_turns:
            assert abs(abs(turns[k - 1]) - ZIGZAG_TURN_DEG) < 1e-6


def test_respond_tune_needs_an_orbit_seeker_before_round_zero_trains(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="needs a seeker with an orbit radius, got 'greedy'"):
        # would train round 0 (timesteps 10**9) before the check if it came late
        evasive.alternate(
            "greedy", rounds=1, respond="tune", timesteps=10**9, episodes=1, out=tmp_path / "t.zip"
        )


def test_evasive_seeds_chooses_on_the_tuning_seeds_and_reports_both(tmp_path: Path) -> None:
    """``benchmarks/evasive_seeds.py`` on two episodes of each kind: every model measured on
    both seed ranges, the chosen one the largest circle settled error on the tuning seeds."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    out = tmp_path / "seeds.json"
    models = {
        "a": "benchmarks/results/evasive_seeds/seed0/evasive_target.zip",
        "b": "multiseek/models/evasive_target.zip",
    }
    result = subprocess.run(
        [sys.executable, "benchmarks/evasive_seeds.py", "--models"]
        + [f"{k}={v}" for k, v in models.items()]
        + ["--tuning-seeds", "10000-10001", "--seeds", "0-1", "--json", str(out)],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    record = json.loads(out.read_text())
    assert set(record["models"]) == {"a", "b"}
    tuning = {k: v["tuning"]["tracking_error_settled"] for k, v in record["models"].items()}
    assert record["chosen"] == max(tuning, key=tuning.__getitem__)
    for name, row in record["models"].items():
        assert row["path"] == models[name]
        assert row["tuning"]["episodes"] == row["evaluation"]["episodes"] == 2
        assert row["tuning"] != row["evaluation"]  # other episodes
    assert (record["tuning_seeds"], record["evaluation_seeds"]) == ("10000-10001", "0-1")
    assert "(chosen)" in result.stdout
