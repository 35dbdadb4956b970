"""``LearnedController``: a saved SB3 seeker acting deterministically, registered as ``dqn``,
``ddpg`` and ``td3`` (the shipped models ``multiseek/models/<algo>.zip``)."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, check_path, register_factory
from baselines.model_io import ALGOS, MODELS_DIR, load_model, read_sidecar
from multiseek.actions import parse_action, velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.observations import build_seeker_observations
from multiseek.views import BeliefView

#: config fields that shape the observation a model expects
OBS_FIELDS = ("obs_mode", "n_seekers", "n_targets", "area_size", "prior_velocity", "entropy_bins")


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
    return cast("NDArray[np.float32]", out[0, i])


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
        label = algo if isinstance(algo, str) else "learned controller"
        check_path(label, "path", path, optional=True)
        if train_config is not None and not isinstance(train_config, ScenarioConfig):
            raise ValueError(
                f"{label} train_config must be a ScenarioConfig or None, got {train_config!r}"
            )
        if model is None:
            if path is None:
                raise ValueError("LearnedController needs a model path or a model")
            if not Path(path).is_file():  # named before its sidecar, which it would lack too
                raise ValueError(f"model {str(path)!r} does not exist")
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
            u = parse_action("seeker", k, "discrete")  # the heading's full-speed velocity
        else:
            u = np.asarray(action, dtype=np.float64).reshape(-1)
        return velocity_to_action(u, self.config.action_mode)


def _shipped_factory(algo: str) -> Callable[..., Controller]:
    def factory(config: ScenarioConfig, seed: int | None = None, **kwargs: Any) -> Controller:
        path = kwargs.pop("path", MODELS_DIR / f"{algo}.zip")
        return LearnedController(config, seed=seed, path=path, algo=algo, **kwargs)

    # its settings are LearnedController's but algo (fixed): make() checks a keyword against them
    signature = inspect.signature(LearnedController.__init__)
    factory.__signature__ = signature.replace(  # type: ignore[attr-defined]
        parameters=[p for n, p in signature.parameters.items() if n not in ("self", "algo")]
    )
    return factory


for _algo in ALGOS:
    register_factory(_algo, _shipped_factory(_algo))


def model_policy(model: Any) -> Callable[[NDArray[np.float32], BeliefView], Any]:
    """``(obs, view) -> action`` of an SB3 model (deterministic), in the model's own action
    mode."""

    def policy(obs: NDArray[np.float32], view: BeliefView) -> Any:
        action, _ = model.predict(obs, deterministic=True)
        return int(action) if np.ndim(action) == 0 else action

    return policy
