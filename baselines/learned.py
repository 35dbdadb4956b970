"""Learned seekers on Stable-Baselines3: ``dqn``, ``ddpg`` and ``td3`` (SPEC 6).

Two presets per algorithm:

* ``paper`` -- Table 1 of the paper: batch 128, replay 1e5, learning rate 5e-4 (DQN) / 1e-3
  (DDPG, TD3), soft target update tau 5e-4 / 1e-3 / 1e-3, warm-up 1000 / 10000 / 10000 steps,
  two hidden layers of 512 and 384 ReLU units (tanh actor output, SB3's default for DDPG/TD3),
  gamma 0.995, the paper's 7-float ``paper`` observation and the paper's ``collision_weight = 1``.
  The paper's exploration "0.9 to 0.1, decay 1666" is an exponential schedule
  ``eps = 0.1 + 0.8 exp(-t / 1666)`` that is within 5 % of its end after ``3 * 1666 = 5000`` steps.
  SB3 only has linear schedules, so it maps to a linear decay 0.9 -> 0.1 over 5000 steps:
  ``exploration_initial_eps=0.9, exploration_final_eps=0.1, exploration_fraction=5000 / T`` for
  DQN, and for DDPG/TD3 a Gaussian action noise (``LinearDecayNoise``) whose standard deviation
  (in units of the action range, actions in [-1, 1]) decays linearly from 0.9 to 0.1 over the
  first 5000 noisy steps (SB3 acts uniformly at random during the warm-up, without noise).
* ``tuned`` -- ours, sized for 2 CPU cores: the normalised relative ``rich`` observation,
  ``collision_weight = 10`` (with the paper's weight 1 the return barely separates 1 % from
  10 % collisions; 10 makes a collision step cost about as much as the whole entropy term),
  gamma 0.98, shorter warm-up, 256-256 networks (about 2x the gradient steps per second of
  512-384 on one thread), a noise of 0.5 -> 0.1 over half the run for DDPG/TD3, and
  continuous actions for DDPG/TD3 (the paper's DDPG/TD3 chose among the headings too).

``LearnedController`` loads a saved model and acts deterministically; it rebuilds the
observation the model was trained on from the ``BeliefView`` when the running env uses another
``obs_mode`` and converts between discrete and continuous actions. The registry names ``dqn``,
``ddpg`` and ``td3`` load the shipped models ``multiseek/models/<algo>.zip``, each with a
sidecar ``<algo>.json`` holding its training config and figures.
"""

from __future__ import annotations

import copy
import json
import math
import time
import warnings
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, register_factory
from multiseek.actions import velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.observations import build_seeker_observations
from multiseek.views import BeliefView
from multiseek.world.dynamics import DISCRETE_VELOCITIES

ALGOS = ("dqn", "ddpg", "td3")
PRESETS = ("paper", "tuned")
MODELS_DIR = Path(__file__).resolve().parent.parent / "multiseek" / "models"
#: evaluation seeds used while training (never the compare seeds 0..99)
EVAL_SEED_BASE = 10_000
#: config fields that shape the observation a model expects
OBS_FIELDS = ("obs_mode", "n_seekers", "n_targets", "area_size", "prior_velocity", "entropy_bins")
METRICS = (
    "tracking_error",
    "tracking_error_settled",
    "collision_rate",
    "average_cost",
    "time_to_localize",
)
#: the paper's exponential exploration decay constant (steps) and its linear equivalent
PAPER_EPS_DECAY = 1666
PAPER_EPS_STEPS = 3 * PAPER_EPS_DECAY


def _sb3() -> Any:
    try:
        import stable_baselines3
    except ModuleNotFoundError as err:  # pragma: no cover - depends on the install
        raise ValueError(
            "learned seekers need the rl extra: pip install 'multiseek[rl]' "
            "(torch and stable-baselines3)"
        ) from err
    return stable_baselines3


def algo_class(algo: str) -> Any:
    """The Stable-Baselines3 class of ``algo`` (``dqn``, ``ddpg`` or ``td3``)."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    return getattr(_sb3(), algo.upper())


# --------------------------------------------------------------------------------------------
# exploration noise


try:  # the registry must import without the rl extra; loading a model then says what is missing
    from stable_baselines3.common.noise import ActionNoise as _NoiseBase
except ModuleNotFoundError:  # pragma: no cover - depends on the install
    _NoiseBase = object  # type: ignore[assignment,misc]


class LinearDecayNoise(_NoiseBase):  # type: ignore[misc,valid-type]
    """Gaussian action noise whose standard deviation (action units, actions in [-1, 1])
    decays linearly from ``sigma_start`` to ``sigma_end`` over ``decay_steps`` calls (one call
    per env step after the warm-up), then stays at ``sigma_end``."""

    def __init__(
        self,
        size: int,
        sigma_start: float = 0.9,
        sigma_end: float = 0.1,
        decay_steps: int = PAPER_EPS_STEPS,
        seed: int | None = None,
        start_step: int = 0,
    ) -> None:
        if sigma_start < 0 or sigma_end < 0 or decay_steps < 0:
            raise ValueError("noise sigmas and decay_steps must be non-negative")
        self.size = int(size)
        self.sigma_start = float(sigma_start)
        self.sigma_end = float(sigma_end)
        self.decay_steps = int(decay_steps)
        self.calls = int(start_step)
        self.rng = np.random.default_rng(seed)

    @property
    def sigma(self) -> float:
        """The current standard deviation."""
        frac = 1.0 if self.decay_steps == 0 else min(self.calls / self.decay_steps, 1.0)
        return self.sigma_start + frac * (self.sigma_end - self.sigma_start)

    def __call__(self) -> NDArray[np.float64]:
        sigma = self.sigma
        self.calls += 1
        return self.rng.normal(0.0, sigma, self.size)

    def reset(self) -> None:
        """Episode boundaries do not change the schedule."""

    def __repr__(self) -> str:
        return (
            f"LinearDecayNoise(sigma {self.sigma_start} -> {self.sigma_end} over "
            f"{self.decay_steps} steps, now {self.sigma:.3f})"
        )


# --------------------------------------------------------------------------------------------
# presets


@dataclass(frozen=True)
class Preset:
    """A training setup: the scenario fields it changes, the SB3 keywords, the exploration."""

    algo: str
    name: str
    config: dict[str, Any]
    kwargs: dict[str, Any]
    #: DDPG/TD3 noise sigma start/end and decay as a fraction of the noisy steps (or None for
    #: ``decay_steps``); DQN uses ``kwargs`` exploration_* instead
    noise: tuple[float, float] | None = None
    noise_fraction: float | None = None
    noise_steps: int | None = None
    #: DQN: linear epsilon decay over this many steps (None: ``exploration_fraction`` as is)
    eps_steps: int | None = None
    notes: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def _paper(algo: str) -> Preset:
    lr = 5e-4 if algo == "dqn" else 1e-3
    tau = 5e-4 if algo == "dqn" else 1e-3
    starts = 1000 if algo == "dqn" else 10_000
    kwargs: dict[str, Any] = dict(
        learning_rate=lr,
        buffer_size=100_000,
        batch_size=128,
        tau=tau,
        gamma=0.995,
        learning_starts=starts,
        policy_kwargs=dict(net_arch=[512, 384]),
    )
    config = {"obs_mode": "paper", "collision_weight": 1.0}
    if algo == "dqn":
        kwargs.update(
            exploration_initial_eps=0.9,
            exploration_final_eps=0.1,
            target_update_interval=1,  # soft update every step, as the paper's tau implies
            train_freq=1,
        )
        return Preset(
            algo,
            "paper",
            {**config, "action_mode": "discrete"},
            kwargs,
            eps_steps=PAPER_EPS_STEPS,
            notes="Table 1",
        )
    return Preset(
        algo,
        "paper",
        {**config, "action_mode": "continuous"},
        kwargs,
        noise=(0.9, 0.1),
        noise_steps=PAPER_EPS_STEPS,
        notes="Table 1",
    )


def _tuned(algo: str) -> Preset:
    config = {"obs_mode": "rich", "collision_weight": 10.0}
    common: dict[str, Any] = dict(
        buffer_size=100_000,
        batch_size=128,
        gamma=0.98,
        policy_kwargs=dict(net_arch=[256, 256]),
    )
    if algo == "dqn":
        kwargs = dict(
            common,
            learning_rate=5e-4,
            learning_starts=1000,
            tau=1.0,
            target_update_interval=1000,
            train_freq=2,
            gradient_steps=1,
            exploration_initial_eps=0.9,
            exploration_final_eps=0.05,
            exploration_fraction=0.3,
            n_steps=3,
        )
        return Preset(algo, "tuned", {**config, "action_mode": "discrete"}, kwargs)
    kwargs = dict(
        common, learning_rate=1e-3, learning_starts=2000, tau=5e-3, train_freq=1, gradient_steps=1
    )
    return Preset(
        algo,
        "tuned",
        {**config, "action_mode": "continuous"},
        kwargs,
        noise=(0.5, 0.1),
        noise_fraction=0.5,
    )


def preset(algo: str, name: str = "tuned") -> Preset:
    """The preset ``name`` (``paper`` or ``tuned``) of ``algo``."""
    algo_class(algo)
    if name == "paper":
        return _paper(algo)
    if name == "tuned":
        return _tuned(algo)
    raise ValueError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")


def training_config(
    p: Preset, base: ScenarioConfig | None = None, **overrides: Any
) -> ScenarioConfig:
    """The scenario a preset trains on: ``base`` (default: the paper's) with the preset's
    fields, then ``overrides``."""
    return ScenarioConfig.from_kwargs(base, **{**p.config, **overrides})


def build_model(
    p: Preset,
    env: Any,
    timesteps: int,
    seed: int | None = 0,
    n_envs: int = 1,
    tensorboard: str | None = None,
    verbose: int = 0,
    **overrides: Any,
) -> Any:
    """A fresh SB3 model of preset ``p`` on ``env`` (a gymnasium env or VecEnv), with the
    exploration schedule sized for ``timesteps`` env steps; ``overrides`` replace SB3 keywords."""
    cls = algo_class(p.algo)
    kwargs = copy.deepcopy({**p.kwargs, **overrides})
    if p.algo == "dqn" and p.eps_steps is not None:
        kwargs["exploration_fraction"] = min(1.0, p.eps_steps / max(timesteps, 1))
    if p.algo != "dqn":
        kwargs["action_noise"] = make_noise(p, timesteps, kwargs["learning_starts"], n_envs, seed)
    return cls(
        "MlpPolicy",
        env,
        seed=seed,
        device="cpu",
        tensorboard_log=tensorboard,
        verbose=verbose,
        **kwargs,
    )


def make_noise(
    p: Preset,
    timesteps: int,
    learning_starts: int,
    n_envs: int = 1,
    seed: int | None = 0,
    done_steps: int = 0,
) -> LinearDecayNoise | None:
    """The decaying Gaussian noise of a DDPG/TD3 preset for a run of ``timesteps`` env steps
    (all envs together); ``done_steps`` of them already taken (resume). SB3 copies it per env
    when ``n_envs > 1``, so the decay is counted per env."""
    if p.noise is None:
        return None
    noisy = max(timesteps - learning_starts, 1)
    if p.noise_steps is not None:
        steps = p.noise_steps
    else:
        steps = int((p.noise_fraction or 0.0) * noisy)
    steps = max(steps // n_envs, 0)
    done = max(done_steps - learning_starts, 0) // n_envs
    return LinearDecayNoise(2, p.noise[0], p.noise[1], steps, seed=seed, start_step=done)


# --------------------------------------------------------------------------------------------
# observations from a BeliefView (so a model runs in an env of another obs_mode)


def observation_from_view(view: BeliefView, config: ScenarioConfig) -> NDArray[np.float32]:
    """The observation of seeker ``view.seeker_index`` in ``config.obs_mode`` (``paper`` or
    ``rich``) from the view's seekers and belief, built by ``multiseek.observations``."""
    i = max(view.seeker_index, 0)
    s, t = view.seekers.shape[0], view.estimate.shape[0]
    if s != config.n_seekers or t != config.n_targets:
        raise ValueError(
            f"the model was trained with {config.n_seekers} seeker(s) and {config.n_targets} "
            f"target(s); this env has {s} and {t}"
        )
    if config.obs_mode not in ("paper", "rich"):
        raise ValueError(f"cannot rebuild a {config.obs_mode!r} observation from a BeliefView")
    collision = np.asarray(view.collision, dtype=np.float64)
    if config.safe_distance != view.config.safe_distance:
        d2 = (view.particles[None, :, :, 0] - view.seekers[:, None, None, 0]) ** 2 + (
            view.particles[None, :, :, 1] - view.seekers[:, None, None, 1]
        ) ** 2
        collision = np.einsum("tn,stn->st", view.weights, d2 < config.safe_distance**2)
    out = build_seeker_observations(
        config,
        np.asarray(view.seekers)[None],
        np.asarray(view.estimate)[None],
        np.asarray(view.spread)[None],
        np.asarray(view.entropy)[None],
        collision[None],
    )
    return out[0, i]


# --------------------------------------------------------------------------------------------
# loading and acting

#: what SB3 would otherwise unpickle from a saved zip and is only needed for training
INFERENCE_OBJECTS: dict[str, Any] = {
    "learning_rate": 0.0,
    "lr_schedule": lambda _: 0.0,
    "exploration_schedule": lambda _: 0.0,
    "action_noise": None,
}


def sidecar_path(path: str | Path) -> Path:
    """The JSON next to a model zip (``td3.zip`` -> ``td3.json``)."""
    return Path(path).with_suffix(".json")


def load_model(path: str | Path, algo: str | None = None) -> Any:
    """A saved SB3 model for inference (CPU, without the replay buffer and the schedules);
    a missing or unreadable file is a ValueError naming the path."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    if algo is None:
        meta = read_sidecar(p, required=False)
        algo = meta.get("algo") if meta else None
    if algo is None:
        raise ValueError(f"model file {str(p)!r}: algorithm unknown (no sidecar {sidecar_path(p)})")
    cls = algo_class(algo)
    try:
        if not zipfile.is_zipfile(p):
            raise ValueError("not a zip archive")
        with warnings.catch_warnings():  # e.g. "n_steps is ignored": training-only settings
            warnings.simplefilter("ignore", UserWarning)
            return cls.load(p, device="cpu", custom_objects=INFERENCE_OBJECTS)
    except Exception as err:
        raise ValueError(f"cannot load {algo} model {str(p)!r}: {err}") from err


def read_sidecar(path: str | Path, required: bool = True) -> dict[str, Any]:
    """The sidecar JSON of a model (training config, command, figures)."""
    side = sidecar_path(path)
    if not side.is_file():
        if required:
            raise ValueError(f"model sidecar {str(side)!r} does not exist")
        return {}
    try:
        data: dict[str, Any] = json.loads(side.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"cannot read model sidecar {str(side)!r}: {err}") from err
    return data


class LearnedController(Controller):
    """A trained SB3 seeker acting deterministically.

    ``path``: the model zip; ``train_config``: the scenario it was trained on (default: from
    the sidecar JSON). The running env may use another ``obs_mode`` (the observation is
    rebuilt from the ``BeliefView``) or ``action_mode`` (velocities map to the nearest of the
    12 headings, headings to full-speed velocities).
    """

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        path: str | Path | None = None,
        algo: str | None = None,
        train_config: ScenarioConfig | None = None,
        model: Any = None,
    ) -> None:
        super().__init__(config, seed)
        if model is None:
            if path is None:
                raise ValueError("LearnedController needs a model path or a model")
            meta = read_sidecar(path, required=train_config is None or algo is None)
            algo = algo or meta.get("algo")
            if train_config is None:
                train_config = ScenarioConfig(**meta["config"])
            model = load_model(path, algo)
        if train_config is None:
            raise ValueError("LearnedController with a model needs its train_config")
        self.model = model
        self.train_config = train_config
        self.path = None if path is None else Path(path)
        self.rebuild = any(getattr(config, f) != getattr(train_config, f) for f in OBS_FIELDS)
        if self.rebuild and train_config.obs_mode == "grid":
            raise ValueError("a grid-observation model needs an env with obs_mode='grid'")
        if self.rebuild and (
            config.n_seekers != train_config.n_seekers or config.n_targets != train_config.n_targets
        ):
            raise ValueError(
                f"model {self.path} was trained with {train_config.n_seekers} seeker(s) and "
                f"{train_config.n_targets} target(s); the env has {config.n_seekers} and "
                f"{config.n_targets}"
            )

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        obs = observation_from_view(view, self.train_config) if self.rebuild else observation
        action, _ = self.model.predict(obs, deterministic=True)
        mode = self.train_config.action_mode
        if mode == "discrete":
            k = int(np.asarray(action).reshape(-1)[0])
            if self.config.action_mode == "discrete":
                return k
            return DISCRETE_VELOCITIES[k].astype(np.float32)
        u = np.asarray(action, dtype=np.float64).reshape(-1)
        return velocity_to_action(u, self.config.action_mode)


def _shipped_factory(algo: str) -> Callable[..., Controller]:
    def factory(config: ScenarioConfig, seed: int | None = None, **kwargs: Any) -> Controller:
        path = kwargs.pop("path", MODELS_DIR / f"{algo}.zip")
        return LearnedController(config, seed=seed, path=path, algo=algo, **kwargs)

    return factory


for _algo in ALGOS:
    register_factory(_algo, _shipped_factory(_algo))


# --------------------------------------------------------------------------------------------
# evaluation and training


def evaluate_policy(
    policy: Callable[[NDArray[np.float32], BeliefView], Any],
    config: ScenarioConfig,
    episodes: int,
    seed: int = EVAL_SEED_BASE,
) -> dict[str, Any]:
    """Mean SPEC 4 metrics of ``policy(obs, view)`` for seeker_0 over ``episodes`` episodes
    with seeds ``seed + k`` (scripted target of ``config``); ``time_to_localize`` is the mean
    over the episodes that localised, plus ``localized`` = their fraction."""
    from multiseek.wrappers import SeekerEnv

    env = SeekerEnv(config=config)
    reset = getattr(policy, "reset", None)
    rows = []
    for k in range(episodes):
        if callable(reset):
            reset(seed + k)
        obs, _ = env.reset(seed=seed + k)
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(policy(obs, env.belief_view()))
            done = term or trunc
        rows.append(env.env.episode_metrics())
    env.close()
    return summarize(rows)


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean of each SPEC 4 metric over episodes (``time_to_localize`` over those that did)."""
    out: dict[str, Any] = {"episodes": len(rows)}
    for key in METRICS:
        vals = [r[key] for r in rows if r.get(key) is not None]
        out[key] = float(np.mean(vals)) if vals else None
    out["localized"] = float(np.mean([r.get("time_to_localize") is not None for r in rows]))
    return out


def model_policy(model: Any) -> Callable[[NDArray[np.float32], BeliefView], Any]:
    """``(obs, view) -> action`` of an SB3 model (deterministic)."""

    def policy(obs: NDArray[np.float32], view: BeliefView) -> Any:
        action, _ = model.predict(obs, deterministic=True)
        return int(action) if np.ndim(action) == 0 else action

    return policy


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

    class EvalOnSeeds(BaseCallback):  # type: ignore[misc]
        """Evaluate every ``eval_every`` env steps on the fixed evaluation seeds; keep the
        checkpoint with the best ``average_cost`` (mean reward, higher is better)."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = eval_every
            self.best = -math.inf
            self.eval_s = 0.0  # wall seconds spent evaluating so far

        def _on_training_start(self) -> None:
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


def save_model(model: Any, path: Path) -> None:
    """Save the policy without the replay buffer and the exploration noise (SB3 never puts
    the replay buffer in the zip; the noise is dropped so that loading needs no custom class)."""
    noise = getattr(model, "action_noise", None)
    model.action_noise = None
    try:
        model.save(path)
    finally:
        model.action_noise = noise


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
    evaluation history, for learning curves). Evaluation uses seeds 10000 + k. With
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
    env = _make_env(cfg, n_envs, seed)
    history: list[dict[str, Any]] = []
    t0 = time.time()
    done_before = 0
    if resume is not None:
        resume = Path(resume)
        if not resume.is_file():
            raise ValueError(f"checkpoint {str(resume)!r} does not exist")
        cls = algo_class(algo)
        try:
            model = cls.load(resume, env=env, device="cpu", custom_objects={"action_noise": None})
        except Exception as err:
            raise ValueError(f"cannot resume from {str(resume)!r}: {err}") from err
        done_before = int(model.num_timesteps)
        resume_replay = Path(str(resume.with_suffix("")) + "_replay.pkl")
        if resume_replay.is_file():
            model.load_replay_buffer(resume_replay)
            log(f"resumed replay buffer {resume_replay} ({model.replay_buffer.size()} transitions)")
        old_hist = Path(str(resume.with_suffix("")).removesuffix(".last") + ".history.json")
        if old_hist.is_file():
            history = json.loads(old_hist.read_text()).get("history", [])
        model.action_noise = make_noise(
            p, done_before + timesteps, model.learning_starts, n_envs, seed, done_before
        )
        log(f"resumed {algo} from {resume} at {done_before} steps")
    else:
        model = build_model(p, env, timesteps, seed, n_envs, tensorboard, **(sb3_overrides or {}))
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
    steps_run = int(model.num_timesteps) - done_before
    best = load_model(out, algo)
    final = evaluate_policy(model_policy(best), cfg, final_episodes or eval_episodes)
    meta: dict[str, Any] = {
        "algo": algo,
        "preset": preset_name,
        "seed": seed,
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
    sidecar_path(out).write_text(json.dumps(meta, indent=2, default=str) + "\n")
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


def _make_env(cfg: ScenarioConfig, n_envs: int, seed: int) -> Any:
    """One monitored ``SeekerEnv``, or for ``n_envs > 1`` the batched ``SeekerVecEnv``
    (``multiseek.vector``, all sub-envs in one Simulator) under a ``VecMonitor``; SB3's
    ``DummyVecEnv`` over ``SeekerEnv`` where that is unavailable."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from multiseek.wrappers import SeekerEnv

    if n_envs <= 1:
        env: Any = Monitor(SeekerEnv(config=cfg))
        env.reset(seed=seed)
        return env
    try:
        from multiseek.vector import SeekerVecEnv

        return VecMonitor(SeekerVecEnv(n_envs, config=cfg, seed=seed))
    except ImportError:  # pragma: no cover - an install without multiseek.vector
        pass

    def factory(k: int) -> Callable[[], Any]:
        return lambda: Monitor(SeekerEnv(config=cfg))

    venv = DummyVecEnv([factory(k) for k in range(n_envs)])
    venv.seed(seed)
    return venv
