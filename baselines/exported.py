"""Policy files exported by ``train-rllib`` and ``train-team`` (the ``multiseek.policies``
format), loaded for a seeker of another env: the file's policy is checked to be the one
expected, and to have been trained with the env's numbers of seekers and targets."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from multiseek.config import ScenarioConfig
from multiseek.policies import load_policy

#: config fields that shape a seeker's observation
OBS_FIELDS = ("obs_mode", "n_seekers", "n_targets", "area_size", "prior_velocity", "entropy_bins")


@dataclass(frozen=True)
class SeekerPolicyFile:
    """A loaded policy file: its ``payload`` (``multiseek.policies.load_policy``), the scenario
    it was trained on and whether the env's observations differ from the training ones
    (``rebuild``: the seeker rebuilds its observation from the ``BeliefView``)."""

    payload: dict[str, Any]
    train_config: ScenarioConfig
    rebuild: bool


def load_seeker_policy(
    path: str | Path, module_id: str, config: ScenarioConfig, label: str = "policy"
) -> SeekerPolicyFile:
    """The policy ``module_id`` of the file ``path`` for a seeker of an env of ``config``; a
    ValueError naming the file when it holds another policy or was trained with other numbers
    of seekers or targets (``label`` names the kind of policy in that message)."""
    payload = load_policy(path)
    if payload.get("module_id") != module_id:
        raise ValueError(
            f"{str(path)!r} holds the {payload.get('module_id')!r} policy, not {module_id!r}"
        )
    env_config = payload.get("env_config")
    if not isinstance(env_config, dict):
        raise ValueError(f"{str(path)!r} holds no env_config: not an exported {label}")
    train = ScenarioConfig(**env_config)
    if (config.n_seekers, config.n_targets) != (train.n_seekers, train.n_targets):
        raise ValueError(
            f"{label} {str(path)!r} was trained with {train.n_seekers} seeker(s) and "
            f"{train.n_targets} target(s); the env has {config.n_seekers} and "
            f"{config.n_targets}"
        )
    rebuild = any(getattr(config, f) != getattr(train, f) for f in OBS_FIELDS)
    return SeekerPolicyFile(payload, train, rebuild)
