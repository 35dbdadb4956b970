"""``Shield``: a safety shield over any seeker controller (registry names ``<name>+shield``).

Shielding in the sense of Alshiekh et al., "Safe Reinforcement Learning via Shielding" (AAAI
2018): the controller proposes, the shield lets the proposal through unless it is unsafe and
then substitutes the nearest safe action. Here "unsafe" is read off the belief, as a controller
must (it never sees the true target): the proposal is unsafe when, holding it for ``horizon`` steps,
the seeker has more than ``mass`` of the belief (the particles predicted by their mean motion,
summed over targets) within the safe distance at one of those steps. Then:

- the substitute is the discrete action (12 headings at full speed and hold) that is safe by
  the same test and whose velocity is nearest the proposed one (Euclidean, in fractions of
  full speed: minimal interference);
- when no discrete action is safe (the seeker is trapped: every way ends inside), it takes the
  way out of ``SafetyGeometry.way_out``: the least stand-off term plus collision mass over the next
  ``escape_horizon`` steps, each action held (greedy's escape rule).

The shield draws no random numbers and the wrapped controller is called exactly as without it,
so an episode in which the shield never intervenes is the same episode bit for bit. Each seeker
is shielded on its own (the team's separation is the controller's business). ``interventions``
counts the decisions it changed since the last ``reset``; ``mass = 1`` lets every proposal
through. The defaults (``mass`` 0.05 over ``horizon`` 3 steps) were chosen on seeds 10,000+
for the learned pair ``mappo`` (docs/team.md, "The safety shield";
``benchmarks/results/shield/``). With ``action_mode="continuous"`` a
substitute is the chosen heading's full-speed velocity (float32).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import FRACTION, POSITIVE_INTEGER, Controller
from baselines.safety import STANDOFF_MARGIN, Array, Prediction, SafetyGeometry
from multiseek.actions import parse_action
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world import dynamics
from multiseek.world.dynamics import DISCRETE_VELOCITIES


class Shield(Controller):
    """A safety shield: ``inner``'s actions, except where holding one for ``horizon`` steps
    puts more than ``mass`` of the belief within the safe distance (module docstring). The
    way out is greedy's escape rule at its defaults: five steps, stand-off radius
    ``safe_distance`` + 5 m, collision weight 1."""

    name = "shield"

    def __init__(
        self, config: ScenarioConfig, inner: Controller, mass: float = 0.05, horizon: int = 3
    ) -> None:
        super().__init__(config)
        self.check_parameters(FRACTION, mass=mass)
        self.check_parameters(POSITIVE_INTEGER, horizon=horizon)
        self.inner = inner
        self.mass = float(mass)
        self.horizon = horizon
        self.safety = SafetyGeometry(config, config.safe_distance + STANDOFF_MARGIN)
        #: the decisions the shield changed since the last ``reset``
        self.interventions = 0
        #: the training scenario of a learned inner controller (None for a scripted one)
        self.train_config = getattr(inner, "train_config", None)

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.interventions = 0

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        proposal = self.inner(observation, view)
        if self.mass >= 1.0:
            return proposal
        index = max(view.seeker_index, 0)
        velocity = self.proposed_velocity(proposal, f"seeker_{index}")
        seeker = np.asarray(view.seekers[index], dtype=np.float64)
        belief = self.safety.predict(view)
        inside = self.safety.mass_inside_along(seeker, velocity[None], belief, self.horizon)
        if inside[0] <= self.mass:
            return proposal
        self.interventions += 1
        choice = self.substitute(velocity, seeker, belief)
        if self.config.action_mode == "discrete":
            return choice
        return DISCRETE_VELOCITIES[choice].astype(np.float32)

    def substitute(self, velocity: Array, seeker: Array, belief: Prediction) -> int:
        """The discrete action that replaces an unsafe ``velocity (2,)`` (fraction of full
        speed) of the seeker at pose ``seeker (3,)``: the safe one nearest it, or the way out
        (five steps ahead) when none is safe, against the ``belief`` predicted one step."""
        g = self.safety
        safe = g.mass_inside_along(seeker, DISCRETE_VELOCITIES, belief, self.horizon) <= self.mass
        if not safe.any():
            return g.way_out(g.candidate_poses(seeker), belief)
        gap = np.hypot(*(DISCRETE_VELOCITIES - velocity).T)
        return int(np.argmin(np.where(safe, gap, np.inf)))

    def proposed_velocity(self, action: Any, agent: str) -> NDArray[np.float64]:
        """The velocity ``[north, east]`` (fraction of full speed, norm at most 1) that
        ``agent``'s action asks for (``multiseek.actions.parse_action``, as the env reads it)."""
        return dynamics.clip_norm(parse_action(agent, action, self.config.action_mode))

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
    return Shield(config, inner, **shield_settings)
