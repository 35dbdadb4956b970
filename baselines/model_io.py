"""Saved Stable-Baselines3 models and their sidecar JSON (learned seekers and evasive targets).

A model is an SB3 zip (``td3.zip``) without its replay buffer and exploration noise; beside it
lies the sidecar ``td3.json`` with its algorithm, training scenario (``config``), command and
figures. The shipped models live in ``multiseek/models``.
"""

from __future__ import annotations

import json
import warnings
import zipfile
from pathlib import Path
from typing import Any

from multiseek import models

#: the SB3 algorithms of the learned seekers and targets
ALGOS = ("dqn", "ddpg", "td3")
MODELS_DIR = models.directory()

#: what SB3 would otherwise unpickle from a saved zip and is only needed for training
INFERENCE_OBJECTS: dict[str, Any] = {
    "learning_rate": 0.0,
    "lr_schedule": lambda _: 0.0,
    "exploration_schedule": lambda _: 0.0,
    "action_noise": None,
}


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


def sidecar_path(path: str | Path) -> Path:
    """The JSON next to a model zip (``td3.zip`` -> ``td3.json``)."""
    return Path(path).with_suffix(".json")


def read_sidecar(path: str | Path, required: bool = True) -> dict[str, Any]:
    """The sidecar JSON of model ``path`` (training config, command, figures); ``{}`` when it
    is missing and not ``required``, else a ValueError naming the file."""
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


def write_sidecar(path: str | Path, meta: dict[str, Any]) -> Path:
    """Write ``meta`` as the sidecar JSON of model ``path`` (indented, values that JSON lacks
    as strings); returns the sidecar's path."""
    side = sidecar_path(path)
    side.write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return side


def save_model(model: Any, path: str | Path) -> None:
    """Save the policy without the replay buffer and the exploration noise (SB3 never puts
    the replay buffer in the zip; the noise is dropped so that loading needs no custom class)."""
    noise = getattr(model, "action_noise", None)
    model.action_noise = None
    try:
        model.save(path)
    finally:
        model.action_noise = noise


def load_model(path: str | Path, algo: str | None = None) -> Any:
    """A saved SB3 model for inference (CPU, without the replay buffer and the schedules);
    ``algo`` defaults to the sidecar's. A missing or unreadable file is a ValueError naming
    the path."""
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


def load_trainable(path: str | Path, algo: str, env: Any = None, what: str = "model") -> Any:
    """A saved model ready to train on (its learning rate and schedules restored, the replay
    buffer empty), attached to ``env`` when given; a missing or unreadable file is a
    ValueError naming it (``what`` says which kind of model, for the message)."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{what} {str(p)!r} does not exist")
    cls = algo_class(algo)
    try:
        with warnings.catch_warnings():
            # SB3 2.9 says a loaded n-step model's ``n_steps`` "is ignored" because its saved
            # replay_buffer_class is NStepReplayBuffer, but the saved replay_buffer_kwargs keep
            # n_steps and gamma, so the returns stay n-step (tests/test_learned.py checks it)
            warnings.filterwarnings(
                "ignore", message=r"`n_steps=\d+` is ignored because a custom", category=UserWarning
            )
            return cls.load(p, env=env, device="cpu", custom_objects={"action_noise": None})
    except Exception as err:
        raise ValueError(f"cannot load {algo} {what} {str(p)!r}: {err}") from err
