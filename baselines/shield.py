"""``Shield``: a safety shield over any seeker controller (registry names ``<name>+shield``).

Shielding in the sense of Alshiekh et al., "Safe Reinforcement Learning via Shielding" (AAAI
2018): the controller proposes, the shield lets the proposal through unless it is unsafe and
then substitutes the nearest safe action. Here "unsafe" is read off the belief, as a controller
must (it never sees the true target): the proposal is unsafe when, holding it for ``horizon`` steps,
the seeker has more than ``mass`` of the belief (the particles predicted by their mean motion,
summed over targets) within the safe distance at one of those steps. Then:

- the substitute is the discrete action (12 headings at full speed and hold) that is safe by
  the same test and whose velocity is nearest the proposed one (Euclidean, in fractions of
  full speed: minimal interference), among those that do not end within ``spacing`` metres
  of where a seeker of lower index, already decided this step, is going (when there are
  such: two seekers at one point, given the same substitute, would stay together and see the
  target along one line);
- when no discrete action is safe (the seeker is trapped: every way ends inside), it takes the
  way out of ``SafetyGeometry.way_out``: the least stand-off term plus collision mass over the next
  ``escape_horizon`` steps, each action held (greedy's escape rule).

The shield draws no random numbers and the wrapped controller is called exactly as without it,
so an episode in which the shield never intervenes is the same episode bit for bit. Each seeker
is shielded on its own; of the team it knows only where the seekers of lower index decided in
the same step are going (the env asks its seekers in order), and uses that only to keep a
substitute out of their way (``spacing = 0``: not at all). ``interventions``
counts the decisions it changed since the last ``reset``; ``mass = 1`` lets every proposal
through. The defaults (``mass`` 0.05 over ``horizon`` 3 steps, ``spacing`` 5 m) were chosen
on seeds 10,000+ for the learned pair ``mappo`` (docs/team.md, "The safety shield";
``benchmarks/results/shield/`` and ``shield_spacing/``). With ``action_mode="continuous"`` a
substitute is the chosen heading's full-speed velocity (float32).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import FRACTION, NON_NEGATIVE, POSITIVE_INTEGER, Controller
from baselines.safety import STANDOFF_MARGIN, Prediction, SafetyGeometry
from multiseek.actions import parse_action
from multiseek.arrays import FloatArray
from multiseek.config import ScenarioConfig
from multiseek.metrics import SEPARATION_DISTANCE
from multiseek.views import BeliefView
from multiseek.world import dynamics
from multiseek.world.dynamics import DISCRETE_VELOCITIES


class Shield(Controller):
    """A safety shield: ``inner``'s actions, except where holding one for ``horizon`` steps
    puts more than ``mass`` of the belief within the safe distance (module docstring). The
    way out is greedy's escape rule at its defaults: five steps, stand-off radius
    ``safe_distance`` + 5 m, collision weight 1. ``spacing`` (metres, default the
    separation metric's 5 m): a substitute keeps that far from the next positions of the
    seekers of lower index decided in the same step, where some safe action does."""

    name = "shield"

    def __init__(
        self,
        config: ScenarioConfig,
        inner: Controller,
        mass: float = 0.05,
        horizon: int = 3,
        spacing: float = SEPARATION_DISTANCE,
    ) -> None:
        super().__init__(config)
        self.check_parameters(FRACTION, mass=mass)
        self.check_parameters(POSITIVE_INTEGER, horizon=horizon)
        self.check_parameters(NON_NEGATIVE, spacing=spacing)
        self.inner = inner
        self.mass = float(mass)
        self.horizon = horizon
        self.spacing = float(spacing)
        #: the step being decided and, by seeker index, the pose and velocity (fraction of full
        #: speed) of each seeker decided in it so far (as the shield let it through or
        #: replaced it); their next positions are worked out only when a substitute needs them
        self._decided: tuple[int, dict[int, tuple[FloatArray, FloatArray]]] = (-1, {})
        self.safety = SafetyGeometry(config, config.safe_distance + STANDOFF_MARGIN)
        #: the decisions the shield changed since the last ``reset``
        self.interventions = 0
        #: the training scenario of a learned inner controller (None for a scripted one)
        self.train_config = getattr(inner, "train_config", None)

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.interventions = 0
        self._decided = (-1, {})

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        proposal = self.inner(observation, view)
        if self.mass >= 1.0:
            return proposal
        index = max(view.seeker_index, 0)
        velocity = self.proposed_velocity(proposal, f"seeker_{index}")
        seeker = np.asarray(view.seekers[index], dtype=np.float64)
        step, decided = self._decided
        if step != view.step:  # a new step: nobody decided yet
            decided = {}
            self._decided = (view.step, decided)
        belief = self.safety.predict(view)
        inside = self.safety.mass_inside_along(seeker, velocity[None], belief, self.horizon)
        if inside[0] <= self.mass:
            decided[index] = (seeker, velocity)
            return proposal
        self.interventions += 1
        # the seekers before this one in the env's order (the same answer when asked again)
        before = [decided[k] for k in sorted(decided) if k < index] if self.spacing > 0 else []
        others = np.array([self._next_position(*d) for d in before]).reshape(-1, 2)
        choice = self.substitute(velocity, seeker, belief, others)
        decided[index] = (seeker, DISCRETE_VELOCITIES[choice])
        if self.config.action_mode == "discrete":
            return choice
        return DISCRETE_VELOCITIES[choice].astype(np.float32)

    def substitute(
        self,
        velocity: FloatArray,
        seeker: FloatArray,
        belief: Prediction,
        others: FloatArray | None = None,
    ) -> int:
        """The discrete action that replaces an unsafe ``velocity (2,)`` (fraction of full
        speed) of the seeker at pose ``seeker (3,)``: the safe one nearest it (among those
        ending at least ``spacing`` from each of ``others (K, 2)``, the next positions of
        seekers already decided, where there are such), or the way out (five steps ahead) when
        none is safe, against the ``belief`` predicted one step."""
        g = self.safety
        safe = g.mass_inside_along(seeker, DISCRETE_VELOCITIES, belief, self.horizon) <= self.mass
        if not safe.any():
            return g.way_out(g.candidate_poses(seeker), belief)
        if others is not None and len(others) and self.spacing > 0:
            ends = g.candidate_poses(seeker)[:, None, :2] - others[None]  # (13, K, 2)
            apart = np.all(np.hypot(ends[..., 0], ends[..., 1]) >= self.spacing, axis=1)
            if (safe & apart).any():
                safe = safe & apart
        gap = np.hypot(*(DISCRETE_VELOCITIES - velocity).T)
        return int(np.argmin(np.where(safe, gap, np.inf)))

    def _next_position(self, seeker: FloatArray, velocity: FloatArray) -> NDArray[np.float64]:
        """Where the seeker at pose ``seeker (3,)`` is after flying ``velocity (2,)``
        (fraction of full speed) for one step: ``[n, e]`` metres (the env's kinematics)."""
        moved = dynamics.move_seekers(seeker[None, None], velocity[None, None], self.config)
        return moved[0, 0, :2]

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
    from baselines.base import check_keywords, make

    shield_settings = {k[len("shield_") :]: v for k, v in kwargs.items() if k.startswith("shield_")}
    inner_settings = {k: v for k, v in kwargs.items() if not k.startswith("shield_")}
    check_keywords(f"{name}+shield", Shield, shield_settings, prefix="shield_")
    inner = make(name, config, seed=seed, **inner_settings)
    return Shield(config, inner, **shield_settings)
