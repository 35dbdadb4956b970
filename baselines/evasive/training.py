"""Training an evasive target (SB3, TD3 by default) against a seeker in ``TargetEnv``."""

from __future__ import annotations

from typing import Any

from baselines import learned
from baselines.evasive.seekers import Seeker
from baselines.evasive.target import TARGET_ALGOS, target_scenario
from multiseek.wrappers import TargetEnv

#: SB3 keywords of the target's TD3/DDPG beside the ``tuned`` seeker preset: a 13-float
#: observation and a 2-float action need no 256-256 network (128-128 trains ~2x faster)
TARGET_SB3: dict[str, Any] = {"policy_kwargs": {"net_arch": [128, 128]}}


def sb3_overrides_for(
    p: learned.Preset, timesteps: int, extra: dict[str, Any] | None
) -> dict[str, Any]:
    """The preset's warm-up shortened for short runs (at most a fifth of the run)."""
    out = dict(TARGET_SB3) if p.algo != "dqn" else {}
    starts = int(p.kwargs.get("learning_starts", 0))
    out["learning_starts"] = max(1, min(starts, timesteps // 5))
    out.update(extra or {})
    return out


def train_target(
    seeker: Seeker,
    timesteps: int,
    seed: int = 0,
    algo: str = "td3",
    model: Any = None,
    progress_bar: bool = False,
    sb3_overrides: dict[str, Any] | None = None,
) -> Any:
    """Train (or, with ``model``, continue training) a target of ``algo`` against ``seeker``
    for ``timesteps`` env steps in ``TargetEnv``; returns the SB3 model. The target's scenario
    is ``seeker.config`` (learned-target mode; continuous target actions except for DQN)."""
    import torch
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    if algo not in TARGET_ALGOS:
        raise ValueError(f"unknown target algorithm {algo!r}; choose from {TARGET_ALGOS}")
    cfg = target_scenario(seeker.config, algo)
    env: Any = Monitor(TargetEnv(seeker_policy=seeker.policy(cfg), config=cfg))
    p = learned.preset(algo, "tuned")
    if model is None:
        model = learned.build_model(
            p, env, timesteps, seed=seed, **sb3_overrides_for(p, timesteps, sb3_overrides)
        )
        reset = True
    else:
        model.set_env(env)
        if model.replay_buffer is None or model.replay_buffer.size() == 0:
            # a model loaded from disk has no replay buffer: collect a fresh warm-up first
            model.learning_starts = model.num_timesteps + max(1, min(1000, timesteps // 5))
        if algo != "dqn":
            model.action_noise = learned.make_noise(p, timesteps, 0, 1, seed)
        reset = False
    learned.seed_training_episodes(model, seed, 0 if reset else int(model.num_timesteps))
    model.learn(timesteps, progress_bar=progress_bar, reset_num_timesteps=reset)
    return model
