"""Saved models and their sidecar JSON (``baselines.model_io``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from baselines import model_io


def test_sidecar_round_trip(tmp_path: Path) -> None:
    model = tmp_path / "m.zip"
    assert model_io.sidecar_path(model) == tmp_path / "m.json"
    meta = {"algo": "td3", "config": {"n_seekers": 1}, "path": tmp_path}
    assert model_io.write_sidecar(model, meta) == tmp_path / "m.json"
    assert model_io.read_sidecar(model) == {**meta, "path": str(tmp_path)}  # str for JSON


def test_missing_or_broken_sidecar(tmp_path: Path) -> None:
    model = tmp_path / "m.zip"
    assert model_io.read_sidecar(model, required=False) == {}
    with pytest.raises(ValueError, match=r"m\.json.*does not exist"):
        model_io.read_sidecar(model)
    (tmp_path / "m.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"cannot read model sidecar .*m\.json"):
        model_io.read_sidecar(model)


def test_unknown_algorithm_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown algorithm 'ppo'"):
        model_io.algo_class("ppo")
    with pytest.raises(ValueError, match=r"model file .*none\.zip.* does not exist"):
        model_io.load_model(tmp_path / "none.zip", "td3")
    with pytest.raises(ValueError, match=r"checkpoint .*none\.zip.* does not exist"):
        model_io.load_trainable(tmp_path / "none.zip", "td3", what="checkpoint")
    (tmp_path / "noside.zip").write_bytes(b"PK")
    with pytest.raises(ValueError, match="algorithm unknown"):
        model_io.load_model(tmp_path / "noside.zip")


def test_save_and_load_keep_the_noise_out_of_the_zip(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    from baselines.learned import build_model, preset, training_config
    from multiseek.wrappers import SeekerEnv

    p = preset("td3", "tuned")
    env = SeekerEnv(config=training_config(p, n_particles=100, max_steps=5))
    model = build_model(p, env, timesteps=10, learning_starts=5)
    noise = NormalActionNoise(np.zeros(2), np.ones(2))
    model.action_noise = noise
    path = tmp_path / "t.zip"
    model_io.save_model(model, path)
    assert model.action_noise is noise  # put back after saving
    loaded = model_io.load_model(path, "td3")
    assert loaded.action_noise is None
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
