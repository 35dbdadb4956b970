"""``MappoSeeker`` (registry name ``mappo``): a seeker of the team trained by ``multiseek
train-team`` (MAPPO on TorchRL), acting with torch alone.

The team's actor is shared by its seekers, so each seeker runs the same MLP on its own
observation. The policy file (``multiseek.integrations.torchrl_mappo.export_team_policy``,
format ``multiseek-rllib-mlp-v1`` of ``multiseek.policies``, ``module_id`` ``mappo_seeker``)
holds the MLP's ``(W, b)`` layers mapping a ``rich`` observation to the ``TanhNormal``'s
``[loc_north, loc_east, scale parameters]``. The seeker samples that distribution, as in
training: the velocity fraction ``tanh(loc + scale * z)`` (``[north, east]``, norm clipped to 1
by the env; its nearest heading in a ``discrete`` env) with ``z`` standard normal from the
controller's generator, re-seeded by ``reset(seed)``, so episodes stay deterministic from the
seed. ``sample=False`` flies the mean ``tanh(loc)`` instead, which tracks far worse (the
trained team relies on its own jitter: see ``multiseek/models/MAPPO.md``). The shipped team is
``multiseek/models/mappo_team.pt``.

``MappoTarget``: the target co-trained by ``train-team --co-train-target`` (the file
``<stem>.target.pt`` beside the team policy, ``module_id`` ``mappo_target``, the same MLP
format on the target's own observation) as a target policy of an env with
``learned_target=True``.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, check_path, register_factory
from baselines.exported import load_seeker_policy
from baselines.learned import observation_from_view
from multiseek import models
from multiseek.actions import velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.policies import mlp_forward, tanh_normal_action
from multiseek.views import BeliefView

#: ``module_id`` of a team policy (``multiseek.integrations.torchrl_mappo.MODULE_ID``)
MODULE_ID = "mappo_seeker"
#: ``module_id`` of a co-trained target (``...torchrl_mappo.TARGET_MODULE_ID``)
TARGET_MODULE_ID = "mappo_target"
#: the shipped two-seeker team (multiseek/models/MAPPO.md); ``path=`` loads another
DEFAULT_PATH = models.path("mappo_team.pt")
#: the shipped team trained on the patrol and constant-velocity targets with velocity actions
#: (the controller ``mappo_mixed``; MAPPO.md: for ``action_mode="continuous"``)
MIXED_PATH = models.path("mappo_team_mixed.pt")
#: the shipped ``mappo_mixed`` teams by number of seekers (the same two training steps)
MIXED_PATHS = {2: MIXED_PATH, 3: models.path("mappo_team_mixed_s3.pt")}


class MappoSeeker(Controller):
    """One seeker of a ``train-team`` team. The env must have the team's numbers of seekers
    and targets; its ``obs_mode`` may differ (the observation is rebuilt from the view)."""

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        path: str | Path = DEFAULT_PATH,
        sample: bool = True,
    ) -> None:
        super().__init__(config, seed)
        check_path("mappo", "path", path)
        if not isinstance(sample, (bool, np.bool_)):
            raise ValueError(f"mappo sample must be True or False, got {sample!r}")
        self.sample = bool(sample)
        policy = load_seeker_policy(path, MODULE_ID, config, label="team policy")
        _check_tanh_box(path, policy.payload)
        self.payload = policy.payload
        self.train_config = policy.train_config
        self.rebuild = policy.rebuild

    def velocity(self, observation: NDArray[np.float32]) -> NDArray[np.float64]:
        """The velocity fraction ``[north, east]`` in ``[-1, 1]`` for one observation of the
        team's ``obs_mode``: a sample of the policy (one draw of the controller's generator)
        or, with ``sample=False``, its mean action."""
        return tanh_box_velocity(self.payload, observation, self.rng if self.sample else None)

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        obs = observation_from_view(view, self.train_config) if self.rebuild else observation
        return velocity_to_action(self.velocity(obs), self.config.action_mode)


class MappoTarget:
    """The target of a ``train-team --co-train-target`` run as a policy ``(obs, view) ->
    action`` for ``target_j`` of an env with ``learned_target=True`` and the team's numbers of
    seekers and targets (the ``view`` is not used). It samples its ``TanhNormal`` as in
    training (noise from its generator, re-seeded by ``reset(seed)``), or flies the mean
    ``tanh(loc)`` with ``sample=False``; the velocity fraction is turned into an action of the
    env's ``target_actions``."""

    def __init__(
        self, config: ScenarioConfig, path: str | Path, seed: int | None = None, sample: bool = True
    ) -> None:
        if not config.learned_target:
            raise ValueError(
                "MappoTarget drives a learned target: the env needs learned_target=True"
            )
        policy = load_seeker_policy(path, TARGET_MODULE_ID, config, label="target policy")
        _check_tanh_box(path, policy.payload)
        self.payload = policy.payload
        self.train_config = policy.train_config
        self.mode = config.target_actions
        self.sample = bool(sample)
        self.rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; ``seed`` re-seeds the sampling noise."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def __call__(self, observation: NDArray[np.float32], view: BeliefView | None = None) -> Any:
        u = tanh_box_velocity(self.payload, observation, self.rng if self.sample else None)
        return velocity_to_action(u, self.mode)


def _check_tanh_box(path: str | Path, payload: dict[str, Any]) -> None:
    action = payload["action"]
    if action.get("type") != "tanh_box" or "scale" not in action:
        raise ValueError(f"{str(path)!r}: unknown team action {action!r}")


def tanh_box_velocity(
    payload: dict[str, Any], observation: NDArray[np.float32], rng: np.random.Generator | None
) -> NDArray[np.float64]:
    """The velocity fraction ``[north, east]`` in ``[-1, 1]`` of a ``tanh_box`` policy file's
    MLP for one observation: a sample (``dim`` standard normal draws of ``rng``) or, with
    ``rng=None``, its mean action ``tanh(loc)``."""
    import torch

    noise = rng.standard_normal(int(payload["action"]["dim"])) if rng is not None else None
    with torch.no_grad():
        obs = torch.as_tensor(observation, dtype=torch.float32)[None]
        out = mlp_forward(payload, obs)[0]
        action = tanh_normal_action(payload, out, noise)
    return cast("NDArray[np.float64]", action.numpy().astype(np.float64))


def mixed_team_seeker(config: ScenarioConfig, seed: int | None = None, **kwargs: Any) -> Controller:
    """The controller ``mappo_mixed``: a ``MappoSeeker`` of the shipped team for the env's
    number of seekers trained on a mixture of the patrol and constant-velocity targets
    (``MIXED_PATHS``; ``path=`` loads another). A ValueError names ``n_seekers`` when no team
    of that size is shipped."""
    if "path" not in kwargs:
        path = MIXED_PATHS.get(config.n_seekers)
        if path is None:
            raise ValueError(
                f"no shipped mappo_mixed team for n_seekers={config.n_seekers} "
                f"(shipped: {', '.join(str(n) for n in sorted(MIXED_PATHS))})"
            )
        kwargs = {**kwargs, "path": path}
    return MappoSeeker(config, seed, **kwargs)


register_factory("mappo", MappoSeeker)
# mappo_mixed's settings are MappoSeeker's: make() checks a keyword against them
_signature = inspect.signature(MappoSeeker.__init__)
mixed_team_seeker.__signature__ = _signature.replace(  # type: ignore[attr-defined]
    parameters=[p for n, p in _signature.parameters.items() if n != "self"]
)
register_factory("mappo_mixed", mixed_team_seeker)
