"""Training a learned seeker (``train``): the SB3 run, its evaluation on fixed seeds (through
the one episode runner, ``multiseek.rollout``), the best checkpoint and the sidecar JSON."""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.learned.controller import model_policy
from baselines.learned.presets import (
    build_model,
    make_noise,
    preset,
    seed_training_episodes,
    training_config,
)
from baselines.model_io import load_model, load_trainable, save_model, write_sidecar
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import summarize_episodes
from multiseek.rng import training_seed
from multiseek.rollout import rollout
from multiseek.views import BeliefView
from multiseek.wrappers import Policy, hold_policy, keep_velocity_policy

#: evaluation seeds used while training (never the compare seeds 0..99)
EVAL_SEED_BASE = 10_000


def evaluate_policy(
    policy: Callable[[NDArray[np.float32], BeliefView], Any],
    config: ScenarioConfig,
    episodes: int,
    seed: int = EVAL_SEED_BASE,
) -> dict[str, Any]:
    """Mean SPEC 4 metrics of ``policy(obs, view)`` flying seeker_0 over ``episodes`` episodes
    with seeds ``seed + k``, the others as in ``SeekerEnv`` (teammates hold; the scripted
    target of ``config``, or in learned-target mode targets that keep their velocity);
    ``time_to_localize`` is the mean over the episodes that localised, plus ``localized`` =
    their fraction."""
    env = MultiSeekEnv(config=config)
    policies: dict[str, Policy] = {"seeker_0": policy}
    policies.update(dict.fromkeys(env.seekers[1:], hold_policy(config.action_mode)))
    policies.update(dict.fromkeys(env.targets, keep_velocity_policy(config.target_actions)))
    rows = [rollout(env, policies, seed=seed + k).metrics for k in range(episodes)]
    env.close()
    return summarize_episodes(rows).mean_row()


def _make_callback(
    eval_config: ScenarioConfig,
    eval_every: int,
    eval_episodes: int,
    best_path: Path | None,
    history: list[dict[str, Any]],
    t0: float,
    log: Callable[[str], None],
    history_path: Path | None = None,
    max_seconds: float | None = None,
) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class EvalOnSeeds(BaseCallback):
        """Evaluate every ``eval_every`` env steps on the fixed evaluation seeds; keep the
        checkpoint with the best ``average_cost`` (mean reward, higher is better)."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = eval_every
            self.best = -math.inf
            self.eval_s = 0.0  # wall seconds spent evaluating so far

        def _on_training_start(self) -> None:
            if eval_every > 0:
                self.next_eval = (self.num_timesteps // eval_every + 1) * eval_every
            if history:
                self.best = max(h["average_cost"] for h in history)

        def _on_step(self) -> bool:
            if eval_every > 0 and self.num_timesteps >= self.next_eval:
                self.next_eval += eval_every
                self.evaluate()
            if max_seconds is not None and time.time() - t0 > max_seconds:
                log(f"time budget of {max_seconds:.0f} s spent at {self.num_timesteps} steps")
                if eval_every > 0 and (
                    not history or history[-1]["timesteps"] < self.num_timesteps
                ):
                    self.evaluate()
                return False
            return True

        def evaluate(self) -> None:
            start = time.time()
            result = evaluate_policy(model_policy(self.model), eval_config, eval_episodes)
            now = time.time()
            self.eval_s += now - start
            result.update(timesteps=int(self.num_timesteps), wall_s=now - t0, eval_s=self.eval_s)
            history.append(result)
            if history_path is not None:
                _write_history(history_path, eval_config, history)
            self.logger.record("eval/tracking_error_settled", result["tracking_error_settled"])
            self.logger.record("eval/collision_rate", result["collision_rate"])
            self.logger.record("eval/average_cost", result["average_cost"])
            better = result["average_cost"] > self.best
            if better:
                self.best = result["average_cost"]
                if best_path is not None:
                    save_model(self.model, best_path)
            log(
                f"eval @ {self.num_timesteps}: settled error "
                f"{result['tracking_error_settled']:.2f} m, collisions "
                f"{100 * result['collision_rate']:.1f} %, cost {result['average_cost']:.3f}"
                + (" (best)" if better else "")
            )

    return EvalOnSeeds()


@dataclass
class TrainResult:
    """What ``train`` produced: paths, the eval history, the final evaluation, timings."""

    model_path: Path
    last_path: Path
    history_path: Path
    history: list[dict[str, Any]]
    final: dict[str, Any]
    meta: dict[str, Any]


def train(
    algo: str,
    preset_name: str = "tuned",
    timesteps: int = 100_000,
    seed: int = 0,
    n_envs: int = 1,
    out: str | Path = "runs/model.zip",
    eval_every: int = 10_000,
    eval_episodes: int = 20,
    resume: str | Path | None = None,
    tensorboard: str | None = None,
    progress_bar: bool = False,
    config_overrides: dict[str, Any] | None = None,
    sb3_overrides: dict[str, Any] | None = None,
    final_episodes: int | None = None,
    command: str | None = None,
    max_minutes: float | None = None,
    log: Callable[[str], None] = print,
) -> TrainResult:
    """Train ``algo`` with a preset for ``timesteps`` env steps (more, on ``resume``).

    Writes ``out`` (the best checkpoint by evaluation ``average_cost``, or the last when no
    evaluation ran) with its sidecar JSON, ``<out stem>.last.zip`` plus its replay buffer
    ``<out stem>.last_replay.pkl`` (to resume from), and ``<out stem>.history.json`` (the
    evaluation history, for learning curves). Training episodes start from seed
    ``multiseek.rng.training_seed(seed)``; evaluation uses seeds 10000 + k. With
    ``max_minutes`` training stops (after one last evaluation) once that wall time is spent.
    """
    import torch

    torch.set_num_threads(1)
    p = preset(algo, preset_name)
    cfg = training_config(p, **(config_overrides or {}))
    if tensorboard is not None:
        try:
            import tensorboard as _tb  # noqa: F401
        except ModuleNotFoundError as err:
            raise ValueError(
                "--tensorboard needs the tensorboard package (pip install tensorboard)"
            ) from err
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stem = out.with_suffix("")
    last_path = Path(f"{stem}.last.zip")
    replay_path = Path(f"{stem}.last_replay.pkl")
    history_path = Path(f"{stem}.history.json")
    env = _make_env(cfg, n_envs)
    history: list[dict[str, Any]] = []
    t0 = time.time()
    done_before = 0
    if resume is not None:
        resume = Path(resume)
        model = load_trainable(resume, algo, env=env, what="checkpoint")
        done_before = int(model.num_timesteps)
        resume_replay = Path(str(resume.with_suffix("")) + "_replay.pkl")
        if resume_replay.is_file():
            model.load_replay_buffer(resume_replay)
            saved_envs = int(getattr(model.replay_buffer, "n_envs", n_envs))
            if saved_envs != n_envs:
                raise ValueError(
                    f"--resume {str(resume)!r} was trained with --n-envs {saved_envs}, "
                    f"this run has --n-envs {n_envs}"
                )
            stored = model.replay_buffer.size() * saved_envs  # size() counts rows of n_envs
            log(f"resumed replay buffer {resume_replay} ({stored} transitions)")
        elif hasattr(model, "replay_buffer"):
            log(
                f"no replay buffer beside {resume} ({resume_replay.name}): the run goes on with "
                "an empty one (resume from NAME.last.zip to keep it)"
            )
        resumed_stem = str(resume.with_suffix("")).removesuffix(".last")  # NAME of NAME.last.zip
        old_hist = Path(resumed_stem + ".history.json")
        if old_hist.is_file():
            history = json.loads(old_hist.read_text()).get("history", [])
        # the exploration continues the schedule of the run it resumes (that run's planned
        # total, saved by SB3), never back up to where a longer run would be at this step
        schedule_total = int(getattr(model, "_total_timesteps", 0)) or done_before
        model.action_noise = make_noise(
            p, schedule_total, model.learning_starts, n_envs, seed, done_before
        )
        if algo == "dqn":
            from stable_baselines3.common.utils import LinearSchedule

            decay = model.exploration_fraction * schedule_total
            model.exploration_fraction = min(1.0, decay / max(done_before + timesteps, 1))
            model.exploration_schedule = LinearSchedule(
                model.exploration_initial_eps,
                model.exploration_final_eps,
                model.exploration_fraction,
            )
        log(f"resumed {algo} from {resume} at {done_before} steps")
    else:
        model = build_model(p, env, timesteps, seed, n_envs, tensorboard, **(sb3_overrides or {}))
    seed_training_episodes(model, seed, done_before)
    max_seconds = None if max_minutes is None else 60.0 * max_minutes
    callback = _make_callback(
        cfg, eval_every, eval_episodes, out, history, t0, log, history_path, max_seconds
    )
    model.learn(
        timesteps,
        callback=callback,
        progress_bar=progress_bar,
        reset_num_timesteps=resume is None,
        tb_log_name=f"{algo}_{preset_name}",
    )
    wall = time.time() - t0
    save_model(model, last_path)
    model.save_replay_buffer(replay_path)
    if not history or eval_every <= 0:
        save_model(model, out)
    elif not out.is_file() and resume is not None:
        # no evaluation of this run beat the best before the resume: that best is ``out``
        earlier = Path(resumed_stem + ".zip")
        if earlier.is_file():
            shutil.copyfile(earlier, out)
            log(f"no evaluation beat the best before the resume; {out} is {earlier}")
        else:
            save_model(model, out)
            log(f"no evaluation beat the best before the resume ({earlier} is gone): {out} is last")
    steps_run = int(model.num_timesteps) - done_before
    best = load_model(out, algo)
    final = evaluate_policy(model_policy(best), cfg, final_episodes or eval_episodes)
    meta: dict[str, Any] = {
        "algo": algo,
        "preset": preset_name,
        "seed": seed,
        "train_episode_seed": training_seed(seed, done_before),
        "timesteps": int(model.num_timesteps),
        "n_envs": n_envs,
        "wall_time_s": round(wall, 1),
        "steps_per_s": round(steps_run / wall, 1),
        "max_minutes": max_minutes,
        "best_at": max(history, key=lambda h: h["average_cost"])["timesteps"] if history else None,
        "command": command,
        "sb3": {k: v for k, v in {**p.kwargs, **(sb3_overrides or {})}.items()},
        "noise": None if p.noise is None else {"sigma": list(p.noise)},
        "config": cfg.to_dict(),
        "eval_seeds": f"{EVAL_SEED_BASE}..{EVAL_SEED_BASE + (final_episodes or eval_episodes) - 1}",
        "eval": final,
    }
    write_sidecar(out, meta)
    history_path.write_text(
        json.dumps(
            {"algo": algo, "preset": preset_name, "config": cfg.to_dict(), "history": history},
            indent=2,
        )
        + "\n"
    )
    return TrainResult(out, last_path, history_path, history, final, meta)


def _write_history(
    path: Path, cfg: ScenarioConfig, history: list[dict[str, Any]], **extra: Any
) -> None:
    """The evaluation history as JSON (rewritten after every evaluation)."""
    data = {**extra, "config": cfg.to_dict(), "history": history}
    path.write_text(json.dumps(data, indent=2) + "\n")


def _make_env(cfg: ScenarioConfig, n_envs: int) -> Any:
    """One monitored ``SeekerEnv``, or for ``n_envs > 1`` the batched ``SeekerVecEnv``
    (``multiseek.vector``, all sub-envs in one Simulator) under a ``VecMonitor``; unseeded
    (``train`` seeds the model's env with the training episodes' seeds)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import VecMonitor

    from multiseek.vector import SeekerVecEnv
    from multiseek.wrappers import SeekerEnv

    if n_envs <= 1:
        return Monitor(SeekerEnv(config=cfg))
    return VecMonitor(SeekerVecEnv(n_envs, config=cfg))
