"""The shipped model files (SB3 zips, exported RLlib policies, their JSON and cards), found
with ``importlib.resources`` so that an installed wheel finds them as a checkout does."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def directory() -> Path:
    """The folder that holds the shipped models."""
    folder = files(__name__)
    if not isinstance(folder, Path):  # pragma: no cover - only for a zipped install
        raise OSError(f"the shipped models are not on the file system ({folder!s}); unzip it")
    return folder


def path(name: str) -> Path:
    """The shipped model file ``name`` (e.g. ``"td3.zip"``); it need not exist yet."""
    if not name or Path(name).name != name or name.startswith("."):
        raise ValueError(f"name must be a file name in multiseek/models, got {name!r}")
    return directory() / name
