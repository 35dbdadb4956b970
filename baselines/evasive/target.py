"""The evasive target: its scenario (learned-target mode, continuous velocity actions), the
trained policy ``TargetPolicy`` and saving and loading it (the shipped
``multiseek/models/evasive_target.zip``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.model_io import (
    MODELS_DIR,
    load_model,
    read_sidecar,
    save_model,
    sidecar_path,
    write_sidecar,
)
from baselines.model_io import load_trainable as load_trainable_model
from multiseek.actions import parse_action, velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView

EVASIVE_MODEL = MODELS_DIR / "evasive_target.zip"
TARGET_ALGOS = ("td3", "ddpg", "dqn")
TARGET_REWARDS = ("tracking_error", "entropy")
#: the scenario fields a learned evasive target needs (continuous velocity actions)
EVASIVE_FIELDS: dict[str, Any] = {"learned_target": True, "target_action_mode": "continuous"}


def evasive_config(base: ScenarioConfig | None = None, **overrides: Any) -> ScenarioConfig:
    """The scenario of an evasive target: ``base`` (default: the paper's) in learned-target
    mode with continuous target actions, then ``overrides``."""
    cfg = ScenarioConfig.from_kwargs(base, **overrides)
    changes = {k: v for k, v in EVASIVE_FIELDS.items() if k not in overrides}
    return cfg.replace(**changes)


def target_scenario(config: ScenarioConfig, algo: str = "td3") -> ScenarioConfig:
    """The learned-target scenario of ``config`` for a target of ``algo``."""
    mode = "discrete" if algo == "dqn" else "continuous"
    return config.replace(learned_target=True, target_action_mode=mode)


class TargetPolicy:
    """A trained SB3 target acting deterministically: ``policy(obs, view) -> action``.

    ``obs`` is the target's own observation (``TargetEnv`` / ``target_i`` of the parallel env);
    the ``view`` is not used. The model's velocity (fraction of ``target_speed``, ``[north,
    east]``) is returned as a float32 ``(2,)`` for ``target_actions == "continuous"`` or as the
    nearest of the 12 headings (hold under half speed) for ``"discrete"``.
    """

    def __init__(
        self,
        model: Any,
        train_config: ScenarioConfig,
        config: ScenarioConfig | None = None,
        path: Path | None = None,
        meta: dict[str, Any] | None = None,
    ) -> None:
        self.model = model
        self.train_config = train_config
        self.config = config or train_config
        self.path = path
        self.meta = meta or {}
        if self.config.n_seekers != train_config.n_seekers:
            where = f"model {str(path)!r}" if path else "the target model"
            raise ValueError(
                f"{where} was trained against {train_config.n_seekers} seeker(s); "
                f"the env has {self.config.n_seekers}"
            )
        self.mode = self.config.target_actions
        self.algo = self.meta.get("algo") or type(model).__name__.lower()

    def velocity(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """The velocity ``(2,)`` [north, east] as a fraction of ``target_speed``, norm <= 1."""
        action, _ = self.model.predict(np.asarray(obs, dtype=np.float32), deterministic=True)
        if self.train_config.target_actions == "discrete":
            return parse_action("target", int(np.asarray(action).reshape(-1)[0]), "discrete")
        u = np.asarray(action, dtype=np.float64).reshape(-1)[:2]
        return u / max(float(np.linalg.norm(u)), 1.0)

    def __call__(self, obs: NDArray[np.float32], view: BeliefView | None = None) -> Any:
        return velocity_to_action(self.velocity(obs), self.mode)

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to re-seed."""


def save_target(model: Any, path: Path, meta: dict[str, Any]) -> None:
    """Write the model zip (no replay buffer, no noise) and its sidecar JSON ``meta``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, path)
    write_sidecar(path, meta)


def load_target(path: str | Path, config: ScenarioConfig | None = None) -> TargetPolicy:
    """A saved target model (zip + sidecar JSON) as a ``TargetPolicy`` for ``config`` (default:
    its training scenario). A missing or unreadable file is a ValueError naming the path."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"evasive target model {str(p)!r} does not exist")
    meta = read_sidecar(p, required=True)
    try:
        algo = meta["algo"]
        train_config = ScenarioConfig(**meta["config"])
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"evasive target sidecar {str(sidecar_path(p))!r} is not valid: {err}"
        ) from err
    if not train_config.learned_target:  # a seeker's model (its sidecar is a seeker's run)
        raise ValueError(f"{str(p)!r} is a seeker's model, not an evasive target's")
    model = load_model(p, algo)
    return TargetPolicy(model, train_config, config=config, path=p, meta=meta)


def load_trainable(path: str | Path, algo: str = "td3") -> Any:
    """A saved target model ready to train on (its learning rate and schedules restored; the
    replay buffer starts empty); a missing or unreadable file is a ValueError naming it."""
    return load_trainable_model(path, algo, what="target model")


def load_evasive_target(
    config: ScenarioConfig | None = None, path: str | Path | None = None
) -> TargetPolicy:
    """The shipped evasive target ``multiseek/models/evasive_target.zip`` (or ``path``) as a
    policy ``policy(obs, view) -> action`` for the targets of ``config``. Its figures assume
    continuous target actions (``evasive_config``); with discrete ones it flies the nearest of
    the 12 headings."""
    return load_target(EVASIVE_MODEL if path is None else path, config)
