"""``Shield``: a safety shield over any seeker controller (registry names ``<name>+shield``).

Shielding in the sense of Alshiekh et al., "Safe Reinforcement Learning via Shielding" (AAAI
2018): the controller proposes, the shield lets the proposal through unless it is unsafe and
then substitutes the nearest safe action. Here "unsafe" is read off the belief, as a controller
must (it never sees the true target): the proposal is unsafe when the pose it reaches after one
step has more than ``mass`` of the belief (the particles predicted one step by their mean
motion, summed over targets) within the safe distance. Then:

- the substitute is the discrete action (12 headings at full speed and hold) whose pose has at
  most ``mass`` of the belief inside and whose velocity is nearest the proposed one (Euclidean,
  in fractions of full speed: minimal interference);
- when no discrete action is safe (the seeker is trapped: every way ends inside), it takes the
  way out of ``safety.way_out``: the least stand-off term plus collision mass over the next
  ``escape_horizon`` steps, each action held (greedy's escape rule).

The shield draws no random numbers and the wrapped controller is called exactly as without it,
so an episode in which the shield never intervenes is the same episode bit for bit. Each seeker
is shielded on its own (the team's separation is the controller's business). ``interventions``
counts the decisions it changed since the last ``reset``. With ``action_mode="continuous"`` a
substitute is the chosen heading's full-speed velocity (float32).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines import safety
from baselines.base import FRACTION, NON_NEGATIVE, POSITIVE_INTEGER, Controller
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world import dynamics
from multiseek.world.dynamics import DISCRETE_VELOCITIES
from multiseek.world.motion import TargetMotionModel


class Shield(Controller):
    """A safety shield: ``inner``'s actions, except where holding one for ``horizon`` steps
    puts more than ``mass`` of the belief within the safe distance (module docstring).
    ``standoff_margin`` (m) sets the way out's stand-off radius, ``safe_distance +
    standoff_margin``, as greedy's does."""

    name = "shield"

    def __init__(
        self,
        config: ScenarioConfig,
        inner: Controller,
        seed: int | None = None,
        mass: float = 0.25,
        horizon: int = 1,
        escape_horizon: int = 5,
        escape_collision_weight: float = 1.0,
        standoff_margin: float = 5.0,
    ) -> None:
        super().__init__(config, seed)
        self.check_parameters(FRACTION, mass=mass)
        self.check_parameters(POSITIVE_INTEGER, horizon=horizon, escape_horizon=escape_horizon)
        self.check_parameters(
            NON_NEGATIVE,
            escape_collision_weight=escape_collision_weight,
            standoff_margin=standoff_margin,
        )
        self.inner = inner
        self.mass = float(mass)
        self.horizon = horizon
        self.escape_horizon = escape_horizon
        self.escape_collision_weight = float(escape_collision_weight)
        self.standoff_radius = config.safe_distance + float(standoff_margin)
        self.motion = TargetMotionModel.from_config(config)
        #: the decisions the shield changed since the last ``reset``
        self.interventions = 0
        #: the training scenario of a learned inner controller (None for a scripted one)
        self.train_config = getattr(inner, "train_config", None)

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.interventions = 0

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        proposal = self.inner(observation, view)
        velocity = self.proposed_velocity(proposal)
        seeker = np.asarray(view.seekers[max(view.seeker_index, 0)], dtype=np.float64)
        predicted = self.motion.predict_mean(view.particles, self.config.dt)  # (T, N, 4)
        weights = np.asarray(view.weights, dtype=np.float64)
        weights = weights / weights.sum(axis=-1, keepdims=True)
        if self._inside(seeker, velocity[None], predicted, weights)[0] <= self.mass:
            return proposal
        self.interventions += 1
        choice = self.substitute(velocity, seeker, predicted, weights)
        if self.config.action_mode == "discrete":
            return choice
        return DISCRETE_VELOCITIES[choice].astype(np.float32)

    def substitute(
        self,
        velocity: NDArray[np.float64],
        seeker: NDArray[np.float64],
        predicted: NDArray[np.float32],
        weights: NDArray[np.float64],
    ) -> int:
        """The discrete action that replaces an unsafe ``velocity (2,)`` (fraction of full
        speed) of the seeker at pose ``seeker (3,)``: the safe one nearest it, or the way out
        when none is safe (particles ``predicted`` one step ``(T, N, 4)``, normalised
        ``weights (T, N)``)."""
        safe = self._inside(seeker, DISCRETE_VELOCITIES, predicted, weights) <= self.mass
        if not safe.any():
            return safety.way_out(
                safety.candidate_poses(seeker, self.config),
                predicted,
                weights,
                self.escape_horizon,
                self.motion,
                self.config,
                self.standoff_radius,
                self.escape_collision_weight,
            )
        gap = np.hypot(*(DISCRETE_VELOCITIES - velocity).T)
        return int(np.argmin(np.where(safe, gap, np.inf)))

    def proposed_velocity(self, action: Any) -> NDArray[np.float64]:
        """The velocity ``[north, east]`` (fraction of full speed, norm at most 1) that an
        action of the config's mode asks for."""
        if self.config.action_mode == "discrete":
            return np.asarray(DISCRETE_VELOCITIES[int(action)], dtype=np.float64)
        return dynamics.clip_norm(np.asarray(action, dtype=np.float64))

    def _inside(
        self,
        seeker: NDArray[np.float64],
        velocities: NDArray[np.float64],
        predicted: NDArray[np.float32],
        weights: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``safety.mass_inside_along`` over this shield's ``horizon``: ``(A,)``."""
        return safety.mass_inside_along(
            seeker, velocities, predicted, weights, self.horizon, self.motion, self.config
        )

    def __getattr__(self, name: str) -> Any:
        # the wrapped controller's own figures (``fallbacks``, ``team_costs``, ...)
        inner = self.__dict__.get("inner")
        if inner is None or name.startswith("__"):
            raise AttributeError(name)
        return getattr(inner, name)


def shielded(
    name: str, config: ScenarioConfig, seed: int | None = None, **kwargs: Any
) -> Controller:
    """The controller ``name`` (registered) behind a ``Shield``; keyword arguments
    ``shield_<setting>`` go to the shield, the others to the controller."""
    from baselines.base import make

    shield_settings = {k[len("shield_") :]: v for k, v in kwargs.items() if k.startswith("shield_")}
    inner_settings = {k: v for k, v in kwargs.items() if not k.startswith("shield_")}
    inner = make(name, config, seed=seed, **inner_settings)
    return Shield(config, inner, seed=seed, **shield_settings)
