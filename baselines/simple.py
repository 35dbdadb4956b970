"""Reference controllers: ``hover`` (hold at the start), ``random`` (uniform actions) and
``circle`` (fly tangentially around the estimate at a set radius, as FEBOL's circle policy)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, register
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world.dynamics import HOLD_ACTION, N_DISCRETE_ACTIONS


@register("hover")
class Hover(Controller):
    """Hold position (the action ``12``, or a zero velocity)."""

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        if self.config.action_mode == "discrete":
            return HOLD_ACTION
        return np.zeros(2, dtype=np.float32)


@register("random")
class RandomController(Controller):
    """Uniformly random actions from the controller's own generator."""

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        if self.config.action_mode == "discrete":
            return int(self.rng.integers(0, N_DISCRETE_ACTIONS))
        return self.rng.uniform(-1.0, 1.0, size=2).astype(np.float32)


@register("circle")
class Circle(Controller):
    """Orbit the estimated target position at ``radius`` metres, flying tangentially at full
    speed with a radial correction ``gain * (distance - radius) / radius`` toward the orbit.

    The orbit centre is the estimate ``[n, e]`` predicted ``lead`` steps ahead with the
    estimated velocity. Where the orbit would leave the area (a target patrolling near a wall)
    the seeker reverses its direction of orbit on reaching ``wall_margin`` metres from the
    wall, sweeping the arc that lies inside the area instead of sliding along the wall past
    the target. Seeker ``i`` orbits target ``i mod T``; ``clockwise`` picks the initial
    direction.
    """

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        radius: float = 25.0,
        gain: float = 2.0,
        clockwise: bool = True,
        lead: float = 1.0,
        wall_margin: float = 5.0,
    ) -> None:
        super().__init__(config, seed)
        if not radius > 0:
            raise ValueError(f"circle radius must be positive, got {radius!r}")
        if not (lead >= 0 and wall_margin >= 0):
            raise ValueError(
                f"circle lead and wall_margin must be >= 0, got {lead!r}, {wall_margin!r}"
            )
        self.radius = float(radius)
        self.gain = float(gain)
        self.lead = float(lead)
        self.wall_margin = float(wall_margin)
        self.initial_sign = -1.0 if clockwise else 1.0
        self.signs = np.full(config.n_seekers, self.initial_sign)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.signs = np.full(self.config.n_seekers, self.initial_sign)

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        i = max(view.seeker_index, 0)
        c = self.config
        est = view.estimate[i % len(view.estimate)]
        centre = est[:2] + self.lead * c.dt * est[2:]
        me = view.seekers[i, :2]
        u = self._orbit(me, centre, self.signs[i])
        step = me + u * c.seeker_speed * c.dt
        low, high = self.wall_margin, c.area_size - self.wall_margin
        if np.any(((step < low) & (u < 0)) | ((step > high) & (u > 0))):
            self.signs[i] = -self.signs[i]
            u = self._orbit(me, centre, self.signs[i])
        return self.velocity_action(u)

    def _orbit(
        self, me: NDArray[np.floating], centre: NDArray[np.floating], sign: float
    ) -> NDArray[np.float64]:
        """Unit velocity ``[north, east]``: tangent (``sign`` -1 clockwise on the map) plus
        the radial correction toward the orbit."""
        away = np.asarray(me - centre, dtype=np.float64)
        dist = float(np.linalg.norm(away))
        if dist < 1e-6:
            away, dist = np.array([1.0, 0.0]), 1e-6
        radial = away / dist
        tangent = sign * np.array([-radial[1], radial[0]])
        u = tangent - self.gain * (dist - self.radius) / self.radius * radial
        return u / max(float(np.linalg.norm(u)), 1e-9)
