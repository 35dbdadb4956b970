"""Render one episode of a controller to a GIF (every step) or a PNG strip (a few frames)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from baselines.base import POSITIVE_INTEGER, make
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv


def scenario(target: str, n_seekers: int = 1, **kwargs: Any) -> ScenarioConfig:
    """The config of a named target (a scripted motion, or ``evasive``: the shipped model)."""
    if target == "evasive":
        from baselines.evasive import evasive_config

        return evasive_config(n_seekers=n_seekers, **kwargs)
    return ScenarioConfig(n_seekers=n_seekers, target_motion=target, **kwargs)


def target_policies(env: MultiSeekEnv, target: str) -> dict[str, Any]:
    if target != "evasive":
        return {}
    from baselines.evasive import load_evasive_target

    policy = load_evasive_target(env.config)
    return dict.fromkeys(env.targets, policy)


def render_episode(
    controller: str,
    target: str,
    seed: int,
    out: Path,
    *,
    n_seekers: int = 1,
    frames: int = 6,
    log: Path | None = None,
    action_mode: str = "discrete",
) -> dict[str, Any]:
    """Play one episode and write it; with ``log``, also the bearing log of the episode (with
    the true target in extra columns, readable by ``multiseek track``). ``action_mode``: the
    seekers' (``ScenarioConfig.action_mode``). Returns the frame count and the episode
    metrics."""
    from multiseek.rollout import rollout
    from multiseek.tracklog import LogRecorder

    if POSITIVE_INTEGER.problem(frames) is not None:
        raise ValueError(f"frames must be a positive integer, got {frames!r}")
    config = scenario(target, n_seekers, action_mode=action_mode)
    env = MultiSeekEnv(render_mode="rgb_array", config=config)
    ctl = make(controller, config, seed=seed)
    policies: dict[str, Any] = dict.fromkeys(env.seekers, ctl)
    policies.update(target_policies(env, target))
    shots: list[np.ndarray] = []
    recorder = LogRecorder()

    def on_step(e: MultiSeekEnv) -> None:
        frame = e.render()
        assert frame is not None  # rgb_array mode
        shots.append(frame)
        if log is not None:
            recorder.record_simulator(e.simulator)

    episode = rollout(env, policies, seed=seed, on_step=on_step)
    if log is not None:
        recorder.write(log)
    if out.suffix.lower() == ".gif":
        images = [Image.fromarray(f) for f in shots]
        images[0].save(out, save_all=True, append_images=images[1:], duration=150, loop=0)
        count = len(images)
    else:
        # at most one frame per step: more would repeat frames
        pick = np.unique(np.linspace(0, len(shots) - 1, min(frames, len(shots))).round())
        pick = pick.astype(int)
        strip = np.concatenate([shots[i] for i in pick], axis=1)
        Image.fromarray(strip).save(out)
        count = len(pick)
    return {"frames": count, "metrics": episode.metrics}
