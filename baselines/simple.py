"""Reference controllers: ``hover`` (hold at the start), ``random`` (uniform actions) and
``circle`` (fly tangentially around the estimate at a set radius, as FEBOL's circle policy)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, register
from multiseek.config import ScenarioConfig
from multiseek.env import BeliefView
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

    Seeker ``i`` orbits target ``i mod T``; ``clockwise`` picks the direction of the orbit.
    """

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        radius: float = 25.0,
        gain: float = 2.0,
        clockwise: bool = True,
    ) -> None:
        super().__init__(config, seed)
        if not radius > 0:
            raise ValueError(f"circle radius must be positive, got {radius!r}")
        self.radius = float(radius)
        self.gain = float(gain)
        self.sign = -1.0 if clockwise else 1.0

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        i = max(view.seeker_index, 0)
        target = view.estimate[i % len(view.estimate), :2]
        me = view.seekers[i, :2]
        away = me - target
        dist = float(np.linalg.norm(away))
        if dist < 1e-6:
            away, dist = np.array([1.0, 0.0]), 1e-6
        radial = away / dist
        # tangent: radial rotated by -90 deg (clockwise on the map) or +90 deg
        tangent = self.sign * np.array([-radial[1], radial[0]])
        u = tangent - self.gain * (dist - self.radius) / self.radius * radial
        u /= max(float(np.linalg.norm(u)), 1e-9)
        return self.velocity_action(u)
