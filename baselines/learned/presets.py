"""The presets of the learned seekers (``paper``: Table 1 of the paper, ``tuned``: ours; see
``baselines.learned``) and what they set up: the SB3 model and its exploration noise."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.model_io import algo_class
from multiseek.config import ScenarioConfig
from multiseek.rng import training_seed

PRESETS = ("paper", "tuned")
#: the paper's exponential exploration decay constant (steps) and its linear equivalent
PAPER_EPS_DECAY = 1666
PAPER_EPS_STEPS = 3 * PAPER_EPS_DECAY

try:  # the registry must import without the rl extra; loading a model then says what is missing
    from stable_baselines3.common.noise import ActionNoise as _NoiseBase
    from stable_baselines3.common.noise import VectorizedActionNoise
except ModuleNotFoundError:  # pragma: no cover - depends on the install
    _NoiseBase = object  # type: ignore[assignment,misc,unused-ignore]
    VectorizedActionNoise = None  # type: ignore[assignment,misc,unused-ignore]


class LinearDecayNoise(_NoiseBase):
    """Gaussian action noise whose standard deviation (action units, actions in [-1, 1])
    decays linearly from ``sigma_start`` to ``sigma_end`` over ``decay_steps`` calls (one call
    per env step after the warm-up), then stays at ``sigma_end``."""

    def __init__(
        self,
        size: int,
        sigma_start: float = 0.9,
        sigma_end: float = 0.1,
        decay_steps: int = PAPER_EPS_STEPS,
        seed: int | np.random.SeedSequence | None = None,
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


def _preset(
    algo: str, name: str, config: dict[str, Any], kwargs: dict[str, Any], **exploration: Any
) -> Preset:
    """The preset ``name`` of ``algo``: ``config`` in ``algo``'s action mode (``discrete`` for
    DQN, else ``continuous``), the SB3 ``kwargs`` and the ``exploration`` fields of ``Preset``
    (its noise or epsilon schedule, notes)."""
    mode = "discrete" if algo == "dqn" else "continuous"
    return Preset(algo, name, {**config, "action_mode": mode}, kwargs, **exploration)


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
        return _preset(algo, "paper", config, kwargs, eps_steps=PAPER_EPS_STEPS, notes="Table 1")
    return _preset(
        algo,
        "paper",
        config,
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
        return _preset(algo, "tuned", config, kwargs)
    kwargs = dict(
        common, learning_rate=1e-3, learning_starts=2000, tau=5e-3, train_freq=1, gradient_steps=1
    )
    return _preset(algo, "tuned", config, kwargs, noise=(0.5, 0.1), noise_fraction=0.5)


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


def seed_training_episodes(model: Any, seed: int, done_steps: int = 0) -> None:
    """Start the training envs of SB3 ``model`` at ``training_seed(seed, done_steps)`` (sub-env
    ``i`` plus ``i``; ``done_steps``: the env steps of the run it continues). SB3 seeds a
    model's env with the model's seed when it builds or loads the model, which would start
    sub-env ``i`` on seed ``seed + i``, an evaluation seed."""
    model.get_env().seed(training_seed(seed, done_steps))


def make_noise(
    p: Preset,
    timesteps: int,
    learning_starts: int,
    n_envs: int = 1,
    seed: int | None = 0,
    done_steps: int = 0,
) -> LinearDecayNoise | VectorizedActionNoise | None:
    """The decaying Gaussian noise of a DDPG/TD3 preset for a run of ``timesteps`` env steps
    (all envs together); ``done_steps`` of them already taken (resume). With ``n_envs > 1`` one
    noise per env, each on its own stream (``SeedSequence(seed).spawn``; SB3's own
    vectorisation deep-copies one noise, so every env would draw the same numbers), the decay
    counted per env."""
    if p.noise is None:
        return None
    noisy = max(timesteps - learning_starts, 1)
    if p.noise_steps is not None:
        steps = p.noise_steps
    else:
        steps = int((p.noise_fraction or 0.0) * noisy)
    steps = max(steps // n_envs, 0)
    done = max(done_steps - learning_starts, 0) // n_envs
    if n_envs == 1:
        return LinearDecayNoise(2, p.noise[0], p.noise[1], steps, seed=seed, start_step=done)
    streams = np.random.SeedSequence(seed).spawn(n_envs)
    noises: list[Any] = [
        LinearDecayNoise(2, p.noise[0], p.noise[1], steps, seed=stream, start_step=done)
        for stream in streams
    ]
    vectorised = VectorizedActionNoise(noises[0], n_envs)
    vectorised.noises = noises
    return vectorised
