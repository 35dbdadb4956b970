"""Policies trained by ``multiseek train-rllib``, acting without Ray: ``RLlibSeeker`` (a
controller, registry name ``rllib``) and ``RLlibTarget`` (a learned-target policy).

``train-rllib --checkpoint DIR`` writes ``DIR/seeker_policy.pt`` and ``DIR/target_policy.pt``
next to the RLlib checkpoint: the deterministic actor of each policy (RLlib's default PPO MLP,
actor encoder then ``pi`` head) as plain torch tensors with the scenario it was trained on, so
that evaluation needs only torch (the ``rl`` extra), not Ray. Discrete policies act by the
arg-max logit; Box policies by the mean of their Gaussian.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, check_path, register_factory
from baselines.exported import load_seeker_policy
from multiseek import models
from multiseek.actions import velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.policies import load_policy, mlp_forward
from multiseek.views import BeliefView
from multiseek.world.dynamics import DISCRETE_VELOCITIES

#: the shipped seeker policy (multiseek/models/RLLIB.md); ``path=`` loads another
DEFAULT_PATH = models.path("rllib_seeker.pt")


class _MLPPolicy:
    """Deterministic actions of an exported policy in its training action mode."""

    def __init__(self, payload: Mapping[str, Any]) -> None:
        self.payload = payload
        self.train_config = ScenarioConfig(**payload["env_config"])

    def raw_action(self, obs: NDArray[np.float32]) -> tuple[str, Any]:
        """``("discrete", k)`` or ``("box", velocity fraction)`` for one observation."""
        import torch

        with torch.no_grad():
            out = mlp_forward(self.payload, torch.as_tensor(obs, dtype=torch.float32)[None])[0]
        spec = self.payload["action"]
        if spec["type"] == "discrete":
            return "discrete", int(torch.argmax(out))
        return "box", np.clip(out[: spec["dim"]].numpy().astype(np.float64), -1.0, 1.0)


def _to_mode(kind: str, value: Any, mode: str) -> Any:
    """The policy's raw action (a heading index or a velocity fraction) as an action of
    ``mode``, through the one converter of ``multiseek.actions``."""
    if kind == "discrete":
        if mode == "discrete":
            return value
        value = DISCRETE_VELOCITIES[value]  # the heading's full-speed velocity
    return velocity_to_action(value, mode)


class RLlibSeeker(Controller):
    """The seeker policy of a ``train-rllib`` run. The running env may use another
    ``obs_mode`` (the observation is rebuilt from the ``BeliefView``) or ``action_mode``."""

    def __init__(
        self, config: ScenarioConfig, seed: int | None = None, path: str | Path = DEFAULT_PATH
    ) -> None:
        super().__init__(config, seed)
        check_path("rllib", "path", path)
        policy = load_seeker_policy(path, "seeker", config)
        self.policy = _MLPPolicy(policy.payload)
        self.rebuild = policy.rebuild

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        obs = observation
        if self.rebuild:
            from baselines.learned import observation_from_view

            obs = observation_from_view(view, self.policy.train_config)
        kind, value = self.policy.raw_action(obs)
        return _to_mode(kind, value, self.config.action_mode)


class RLlibTarget:
    """The target policy of a ``train-rllib`` run as an embedded policy ``(obs, view) ->
    action`` for ``target_j`` of an env with ``learned_target=True`` and the same scenario."""

    def __init__(self, config: ScenarioConfig, path: str | Path) -> None:
        payload = load_policy(path)
        if payload.get("module_id") != "target":
            raise ValueError(f"{str(path)!r} holds the {payload.get('module_id')!r} policy")
        self.policy = _MLPPolicy(payload)
        self.mode = config.target_actions

    def __call__(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        kind, value = self.policy.raw_action(observation)
        return _to_mode(kind, value, self.mode)


register_factory("rllib", RLlibSeeker)
