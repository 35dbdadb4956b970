"""Learned seekers: presets, training, saving/loading, the shipped models, ``multiseek train``."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines import learned
from baselines.base import make
from baselines.model_io import load_trainable
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.observations import seeker_observation_space
from multiseek.wrappers import SeekerEnv

SMALL: dict[str, Any] = {"n_particles": 200}
#: the keywords of a tiny DQN run for the resume tests (no evaluation, one final episode)
TINY_DQN: dict[str, Any] = dict(
    seed=0, eval_every=0, config_overrides=SMALL, final_episodes=1, log=lambda _: None
)


def _tiny_dqn(out: Path, timesteps: int, **kwargs: Any) -> Any:
    """A tiny run of the paper's DQN into ``out`` (``TINY_DQN``, keywords replaced)."""
    return learned.train("dqn", "paper", timesteps=timesteps, out=out, **{**TINY_DQN, **kwargs})


def test_a_resumed_tuned_dqn_keeps_its_three_step_returns(tmp_path: Path) -> None:
    # SB3 warns on load that n_steps "is ignored"; the saved buffer settings keep it
    p = learned.preset("dqn", "tuned")
    env = SeekerEnv(config=learned.training_config(p, **SMALL))
    model = learned.build_model(p, env, 50, seed=1, policy_kwargs={"net_arch": [8]})
    assert (model.replay_buffer.n_steps, model.replay_buffer.gamma) == (3, 0.98)
    path = tmp_path / "dqn.zip"
    learned.save_model(model, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resumed = load_trainable(path, "dqn", env=env)
    assert type(resumed.replay_buffer) is type(model.replay_buffer)
    assert (resumed.replay_buffer.n_steps, resumed.replay_buffer.gamma) == (3, 0.98)


@pytest.mark.parametrize("algo", learned.ALGOS)
def test_train_save_load_predict(algo: str, tmp_path: Path) -> None:
    p = learned.preset(algo, "tuned")
    cfg = learned.training_config(p, **SMALL)
    env = SeekerEnv(config=cfg)
    model = learned.build_model(
        p, env, 250, seed=1, learning_starts=150, policy_kwargs={"net_arch": [32, 32]}
    )
    model.learn(250)
    path = tmp_path / f"{algo}.zip"
    learned.save_model(model, path)
    loaded = learned.load_model(path, algo)
    obs = np.stack([env.observation_space.sample() for _ in range(8)])
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    ctrl = learned.LearnedController(cfg, path=path, algo=algo, train_config=cfg)
    o, _ = env.reset(seed=3)
    assert env.action_space.contains(ctrl(o, env.belief_view()))


def test_paper_preset_is_table_1() -> None:
    dqn, ddpg, td3 = (learned.preset(a, "paper") for a in learned.ALGOS)
    assert [p.kwargs["learning_rate"] for p in (dqn, ddpg, td3)] == [5e-4, 1e-3, 1e-3]
    assert [p.kwargs["tau"] for p in (dqn, ddpg, td3)] == [5e-4, 1e-3, 1e-3]
    assert [p.kwargs["learning_starts"] for p in (dqn, ddpg, td3)] == [1000, 10_000, 10_000]
    for p in (dqn, ddpg, td3):
        assert p.kwargs["batch_size"] == 128 and p.kwargs["buffer_size"] == 100_000
        assert p.kwargs["gamma"] == 0.995
        assert p.kwargs["policy_kwargs"]["net_arch"] == [512, 384]
        assert p.config["obs_mode"] == "paper" and p.config["collision_weight"] == 1.0
    assert dqn.kwargs["exploration_initial_eps"] == 0.9
    assert dqn.kwargs["exploration_final_eps"] == 0.1
    assert td3.noise == (0.9, 0.1) and td3.noise_steps == 3 * 1666
    env = SeekerEnv(config=learned.training_config(dqn, **SMALL))
    model = learned.build_model(dqn, env, 50_000)
    assert model.exploration_fraction == pytest.approx(3 * 1666 / 50_000)
    assert model.exploration_schedule(1.0) == pytest.approx(0.9)


def test_linear_decay_noise() -> None:
    noise = learned.LinearDecayNoise(2, 0.9, 0.1, decay_steps=100, seed=0)
    assert noise.sigma == pytest.approx(0.9)
    for _ in range(50):
        assert noise().shape == (2,)
    assert noise.sigma == pytest.approx(0.5)
    for _ in range(100):
        noise()
    assert noise.sigma == pytest.approx(0.1)
    big = learned.LinearDecayNoise(2, 0.9, 0.1, 0, seed=0)
    samples = np.stack([big() for _ in range(4000)])
    assert samples.std() == pytest.approx(0.1, rel=0.1)


def test_each_env_of_a_vector_run_draws_its_own_noise() -> None:
    # SB3 would deep-copy one noise per env, so every env would draw the same numbers
    td3 = learned.preset("td3")
    vectorised = learned.make_noise(td3, 10_000, 100, n_envs=4, seed=3)
    rows = vectorised()
    assert rows.shape == (4, 2) and len({tuple(r) for r in rows}) == 4
    again = learned.make_noise(td3, 10_000, 100, n_envs=4, seed=3)
    np.testing.assert_array_equal(again(), rows)  # seeded
    single = learned.make_noise(td3, 10_000, 100, n_envs=1, seed=3)
    assert isinstance(single, learned.LinearDecayNoise)  # one env: as before, bit for bit
    np.testing.assert_array_equal(
        single(), learned.LinearDecayNoise(2, *td3.noise, single.decay_steps, seed=3)()
    )


@pytest.mark.parametrize("mode", ["paper", "rich"])
def test_observation_from_view_matches_env(mode: str) -> None:
    env = MultiSeekEnv(config=ScenarioConfig(obs_mode=mode, n_seekers=2, **SMALL))
    obs, _ = env.reset(seed=5)
    for _ in range(6):
        for agent in env.seekers:
            got = learned.observation_from_view(env.belief_view(agent), env.config)
            np.testing.assert_allclose(got, obs[agent], atol=1e-5)
        obs, *_ = env.step({a: 3 for a in env.agents})


def _acts_in_both_modes(name: str) -> None:
    """Controller ``name`` acts validly in envs of both observation and action modes."""
    for obs_mode, action_mode in (("paper", "discrete"), ("rich", "continuous")):
        cfg = ScenarioConfig(obs_mode=obs_mode, action_mode=action_mode, **SMALL)
        ctrl = make(name, cfg)
        env = SeekerEnv(config=cfg)
        obs, _ = env.reset(seed=0)
        for _ in range(5):
            action = ctrl(obs, env.belief_view())
            assert env.action_space.contains(action)
            obs, *_ = env.step(action)


@pytest.mark.parametrize("algo", learned.ALGOS)
def test_shipped_model_loads_and_adapts(algo: str) -> None:
    path = learned.MODELS_DIR / f"{algo}.zip"
    if not path.is_file():
        pytest.skip(f"{path} not shipped yet")
    meta = learned.read_sidecar(path)
    assert meta["algo"] == algo and "eval" in meta
    model = learned.load_model(path)  # without replay buffer, schedules or noise class
    assert (
        model.observation_space.shape
        == seeker_observation_space(ScenarioConfig(**meta["config"])).shape
    )
    _acts_in_both_modes(algo)


def test_missing_and_corrupt_model_files(tmp_path: Path) -> None:
    missing = tmp_path / "nope.zip"
    with pytest.raises(ValueError, match=r"nope\.zip"):
        learned.load_model(missing, "td3")
    with pytest.raises(ValueError, match=r"model '.*nope\.zip' does not exist"):
        make("td3", ScenarioConfig(), path=missing)
    corrupt = tmp_path / "bad.zip"
    corrupt.write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match=r"bad\.zip"):
        learned.load_model(corrupt, "td3")
    truncated = tmp_path / "cut.zip"
    shipped = learned.MODELS_DIR / "td3.zip"
    if shipped.is_file():
        truncated.write_bytes(shipped.read_bytes()[:5000])
        with pytest.raises(ValueError, match=r"cut\.zip"):
            learned.load_model(truncated, "td3")
    with pytest.raises(ValueError, match="sidecar"):
        learned.LearnedController(ScenarioConfig(), path=corrupt)


def test_cli_train_tiny_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.zip"
    args = ["train", "--algo", "dqn", "--timesteps", "300", "--eval-every", "150"]
    args += ["--eval-episodes", "1", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "tracking_error_settled" in text
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["algo"] == "dqn" and meta["timesteps"] == 300
    assert ScenarioConfig(**meta["config"]).obs_mode == "rich"
    history = json.loads((tmp_path / "m.history.json").read_text())["history"]
    assert [h["timesteps"] for h in history] == [150, 300]
    last = tmp_path / "m.last.zip"
    assert last.is_file() and (tmp_path / "m.last_replay.pkl").is_file()
    # resume for 100 more steps
    assert main([*args[:4], "100", *args[5:], "--resume", str(last)]) == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["timesteps"] == 400
    assert make("dqn", ScenarioConfig(), path=out)
    # resumed into a new --out with no evaluation after the resume (--eval-every over the run):
    # the best so far (the model before the resume) becomes the new --out
    other = tmp_path / "resumed.zip"
    resumed = [*args[:4], "100", "--eval-every", "1000", *args[7:9], "--out", str(other)]
    assert main([*resumed, "--no-progress", "--resume", str(tmp_path / "m.last.zip")]) == 0
    assert other.is_file() and make("dqn", ScenarioConfig(), path=other)


def test_cli_train_n_envs(tmp_path: Path) -> None:
    out = tmp_path / "v.zip"
    args = ["train", "--algo", "td3", "--timesteps", "200", "--n-envs", "2", "--eval-every", "100"]
    assert main([*args, "--eval-episodes", "1", "--out", str(out), "--no-progress"]) == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["n_envs"] == 2 and meta["timesteps"] >= 200


def test_cli_train_errors(tmp_path: Path) -> None:
    base = ["train", "--algo", "td3", "--timesteps", "10", "--no-progress"]
    for flag, value in (("--eval-every", "-5"), ("--max-minutes", "-1")):
        with pytest.raises(SystemExit):  # argparse's one-line refusal
            main([*base, "--out", str(tmp_path / "m.zip"), flag, value])
    assert main([*base, "--out", "/dev/null/m.zip"]) == 2
    assert main([*base, "--out", str(tmp_path / "m.zip"), "--resume", "no.zip"]) == 2
    try:
        import tensorboard  # noqa: F401
    except ModuleNotFoundError:
        assert main([*base, "--out", str(tmp_path / "m.zip"), "--tensorboard", "tb"]) == 2


def test_shipped_rllib_seeker_acts_without_ray() -> None:
    from baselines import rllib_seeker

    payload = rllib_seeker.load_policy(rllib_seeker.DEFAULT_PATH)  # shipped: must be there
    assert payload["module_id"] == "seeker"
    target = rllib_seeker.DEFAULT_PATH.with_name("rllib_target.pt")
    assert rllib_seeker.load_policy(target)["module_id"] == "target"
    _acts_in_both_modes("rllib")


@pytest.mark.parametrize("n_envs", [1, 2])
def test_training_episodes_never_use_evaluation_seeds(
    n_envs: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """SB3 seeds a model's env with the model's seed (sub-env i: seed + i, an evaluation
    seed); ``train`` re-seeds it so the episodes start from ``training_seed``, and a resumed run
    starts past the seeds of the run it continues."""
    from multiseek import vector
    from multiseek.rng import training_seed

    seeds: list[int | None] = []
    batch_reset = vector.SeekerBatch.reset
    env_reset = MultiSeekEnv.reset

    def record_batch(self: Any, ids: Any, given: Any, options: Any = None) -> Any:
        seeds.extend(given)
        return batch_reset(self, ids, given, options)

    def record_env(self: Any, seed: int | None = None, options: Any = None) -> Any:
        seeds.append(seed)
        return env_reset(self, seed=seed, options=options)

    monkeypatch.setattr(vector.SeekerBatch, "reset", record_batch)
    monkeypatch.setattr(MultiSeekEnv, "reset", record_env)
    out = tmp_path / "m.zip"
    common = dict(algo="dqn", timesteps=120, seed=1, n_envs=n_envs, out=out, eval_every=0)
    learned.train(**common, config_overrides=SMALL, final_episodes=1, log=lambda _: None)
    first = training_seed(1)
    assert seeds[:n_envs] == [first + i for i in range(n_envs)]
    seeds.clear()
    resumed = dict(common, timesteps=60, out=tmp_path / "r.zip")
    learned.train(
        **resumed,
        resume=tmp_path / "m.last.zip",
        config_overrides=SMALL,
        final_episodes=1,
        log=lambda _: None,
    )
    done = 120 if n_envs == 1 else 120 - 120 % n_envs
    assert seeds[:n_envs] == [training_seed(1, done) + i for i in range(n_envs)]
    assert not {s for s in seeds if s is not None} & set(range(100))


def test_a_resumed_run_continues_its_exploration_schedule(tmp_path: Path) -> None:
    """DQN's epsilon and DDPG/TD3's noise go on from where the resumed run left them: SB3
    would take the saved decay fraction of the longer total (epsilon back up from 0.1 to 0.5)."""
    from stable_baselines3 import DQN

    _tiny_dqn(tmp_path / "d.zip", 200)
    first = DQN.load(tmp_path / "d.last.zip")
    assert first.exploration_rate == pytest.approx(first.exploration_final_eps)
    seen: list[float] = []
    original = DQN._on_step

    def record(self: Any) -> None:
        original(self)
        seen.append(self.exploration_rate)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(DQN, "_on_step", record)
        _tiny_dqn(tmp_path / "r.zip", 200, resume=tmp_path / "d.last.zip")
    assert max(seen) == pytest.approx(first.exploration_final_eps)  # it did not go back up


def test_resuming_with_another_n_envs_is_a_value_error(tmp_path: Path) -> None:
    _tiny_dqn(tmp_path / "d.zip", 60)
    said: list[str] = []  # the best checkpoint has no replay buffer beside it: said so
    _tiny_dqn(tmp_path / "b.zip", 20, resume=tmp_path / "d.zip", log=said.append)
    assert any("no replay buffer beside" in line for line in said)
    with pytest.raises(ValueError, match="was trained with --n-envs 1, this run has --n-envs 2"):
        _tiny_dqn(tmp_path / "r.zip", 60, n_envs=2, resume=tmp_path / "d.last.zip")
